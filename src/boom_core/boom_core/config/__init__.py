"""Configuration: where the config files are (:mod:`.paths`), the parameter schema of every node
(:mod:`.schema`, the files in ``schemas/``) and the one finite-number check (:mod:`.checks`).

The lowest layer of boom_core: it imports nothing else of boom_core.
"""

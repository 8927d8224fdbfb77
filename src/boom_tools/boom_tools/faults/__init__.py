"""The fault suite (``make faults``): faults injected into the live graph, judged on the recording.

:mod:`.graph` runs the graph and the fault's own node, :mod:`.judge` reads a recording,
:mod:`.catalog` holds one function per fault (inject + judge), :mod:`.runner` runs them, prints the
table and writes docs/reliability.md.
"""

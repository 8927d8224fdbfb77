"""Command-line tools: launch the graph, run executables via the ament index, record/replay MCAP, report."""

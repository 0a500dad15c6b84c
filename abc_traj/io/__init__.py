"""Input and output.

inputs   Checked command-line numbers (with their ranges), folder names and input files (regular, bounded).
outputs  Strict JSON, SIGINT/SIGTERM/SIGHUP handling, a terminal that cannot fail and result folders
         written all or nothing.
schema   The small schema that scene files and saved results are checked against.
scenes   A scene as one checked value (Scene): from the command line, a TOML file or a result.json.
saved    Reading a saved result back (robot, motion, obstacles, panel) and its schema.
plots    Figures in the manner of the paper.
"""

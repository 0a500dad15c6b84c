"""Input and output.

inputs   Checked command-line numbers (with their ranges), folder names and input files (regular, bounded).
outputs  Strict JSON, SIGINT/SIGTERM/SIGHUP handling, a terminal that cannot fail and result folders
         written all or nothing.
scenes   Scene files (TOML or JSON): obstacles and endpoints as command-line arguments.
saved    Reading a saved result back (robot, motion, obstacles, panel).
plots    Figures in the manner of the paper.
"""

"""Input and output.

inputs   Checked command-line numbers (with their ranges) and folder names.
outputs  Strict JSON, SIGINT/SIGTERM handling and result folders written all or nothing.
scenes   Scene files (TOML or JSON): obstacles and endpoints as command-line arguments.
saved    Reading a saved result back (robot, motion, obstacles, panel).
plots    Figures in the manner of the paper.
"""

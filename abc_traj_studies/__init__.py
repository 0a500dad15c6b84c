"""Studies and benchmarks of abc-traj (the paper's cases, other optimisers, the results pages).

They use the library; the library does not import them.

experiments          The paper's cases over many seeds, other optimisers, best-known optima.
results              ``docs/RESULTS.md`` from the experiments.
study_page           The planner study's page.
random_scenes        Random arms and scenes for the planner study.
benchmark_functions  Standard test functions for the optimiser.
"""

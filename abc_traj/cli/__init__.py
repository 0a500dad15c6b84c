"""The command line: ``abc-traj plan|replay|plot|export|batch ...`` and ``abc-traj-plan``.

main    The commands: plan, write the outputs, serve the replay, plot, batch.
command How every command runs: the signal guard, the terminal, the exit codes, the live replay.
args    The arguments of ``abc-traj plan`` and the planning problem they describe.
report  The report of a plan printed on the terminal.
batch   ``abc-traj batch``: the arguments of a batch of plans.
"""

from .main import main, plot_main, replay_main, tool_main

__all__ = ["main", "tool_main", "replay_main", "plot_main"]

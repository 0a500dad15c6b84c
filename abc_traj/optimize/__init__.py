"""Generic optimisers: the Artificial Bee Colony and its parts, local refinements, the registry.

They minimise a function of a vector within bounds and import nothing of the robot side.

abc        The bee colony minimiser (:func:`~abc_traj.optimize.abc.minimize`, ``ABCSolver``).
colony     Its colony and phases (employed, onlooker, scout).
rules      Deb's feasibility order, onlooker probabilities, clean values.
variants   Variants of the move (``MoveVariant``).
objective  The call convention of an objective and its counted budget.
polish     The Nelder-Mead polish of the best source.
refine     Local refinements from a start (Nelder-Mead, SLSQP, CMA-ES).
registry   Optimisers by name (the paper's ABC, scipy DE, NiaPy's ABC).
"""

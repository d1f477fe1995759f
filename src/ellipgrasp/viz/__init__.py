"""Pictures: the scene of a grasp (:mod:`~ellipgrasp.viz.scene`), its interactive page
(:mod:`~ellipgrasp.viz.page`, plotly) and static figures (:mod:`~ellipgrasp.viz.figures`, matplotlib).

Each module imports its plotting package when called, so ``import ellipgrasp`` needs neither.
"""

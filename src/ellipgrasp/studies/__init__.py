"""The studies and their tooling: the paper's set-ups, the demo, the benchmark, the accuracy study
and the reproduction of the paper's experiments. The library never imports this package.
"""

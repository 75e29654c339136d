"""Benchmarks, studies and checks of the toolkit, run as scripts (see README.md, "Benchmarks"):
``speed/`` how fast, ``studies/`` experiments behind docs/results.md, ``verify/`` checks of the
tests themselves; ``benchlib`` is what they share."""

"""Benchmarks of `mbot-lab bench`: one module each, with NAME, HELP, configure(parser), run(args)."""

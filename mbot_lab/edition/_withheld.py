"""The components whose reference implementation this edition leaves out (see `mbot_lab.edition`)."""

WITHHELD: frozenset[str] = frozenset()

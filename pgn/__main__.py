"""`python -m pgn` is the `pgn` command."""

from pgn.entry import pgn

pgn()

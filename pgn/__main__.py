"""`python -m pgn` is the `pgn` command."""

from pgn.trainer.entry import pgn

pgn()

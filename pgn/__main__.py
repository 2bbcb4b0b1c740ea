"""`python -m pgn` is the `pgn` command."""

from pgn.cli import main

main()

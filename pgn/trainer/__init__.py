"""The trainer: the loop, its config, run directories and resume rules, checkpoints, provenance,
callbacks (TensorBoard), and the command-line tools `pgn` and `pgn-tetris`."""

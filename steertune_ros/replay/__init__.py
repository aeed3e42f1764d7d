"""Replay of recorded standstill runs: the bag contract, comparison, and the replay runner."""

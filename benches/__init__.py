"""phri's benchmarks.

- ``benches/benches/core.rs``: criterion benches of the Rust core (``cargo bench -p phri-benches``,
  add ``-- --quick`` for a fast look).
- :mod:`benches.compare`: the Python harness that sets phri's 1 kHz cycle side by side with what a
  user would otherwise write (``python -m benches.compare [--quick] [--json PATH]``).
"""

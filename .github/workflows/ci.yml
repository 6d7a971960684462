# The project's own checks on every push and pull request: exactly `.ci/run` (the README's
# test command, rustfmt, clippy, ruff, the type stub, the documentation site, the main job's
# quick form, the benchmark smoke run, the C ABI and the installed C library, the wheel in a
# fresh venv). The wheels for PyPI are built by wheels.yml.
name: ci

on:
  push:
    branches: [main]
  pull_request:
  workflow_dispatch:

permissions:
  contents: read

concurrency:
  group: ci-${{ github.ref }}
  cancel-in-progress: true

jobs:
  ci:
    runs-on: ubuntu-latest
    timeout-minutes: 30
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - uses: dtolnay/rust-toolchain@stable
        with:
          components: rustfmt, clippy
      - name: .ci/run
        run: bash .ci/run

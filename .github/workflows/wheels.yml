# Wheels and sdist for PyPI. The extension is built against CPython's stable ABI (pyo3
# abi3-py311), so each platform needs one wheel for every CPython >= 3.11. Each wheel is then
# installed on a runner without a Rust toolchain in use and checked with the main job's quick
# form and the pure-API tests, on the oldest and the newest supported Python.
name: wheels

on:
  push:
    tags: ["v*"]
  pull_request:
    paths: ["crates/**", "python/**", "pyproject.toml", "Cargo.toml", "Cargo.lock", ".github/workflows/wheels.yml"]
  workflow_dispatch:

permissions:
  contents: read

jobs:
  wheel:
    name: wheel ${{ matrix.os }} ${{ matrix.target }}
    runs-on: ${{ matrix.os }}
    strategy:
      fail-fast: false
      matrix:
        include:
          - { os: ubuntu-latest, target: x86_64, manylinux: "2_28" }
          - { os: ubuntu-latest, target: aarch64, manylinux: "2_28" }
          - { os: macos-13, target: x86_64 }
          - { os: macos-14, target: aarch64 }
          - { os: windows-latest, target: x64 }
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - uses: PyO3/maturin-action@v1
        with:
          target: ${{ matrix.target }}
          manylinux: ${{ matrix.manylinux || 'auto' }}
          args: --release --out dist
      - uses: actions/upload-artifact@v4
        with:
          name: wheel-${{ matrix.os }}-${{ matrix.target }}
          path: dist/*.whl

  sdist:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: PyO3/maturin-action@v1
        with:
          command: sdist
          args: --out dist
      - uses: actions/upload-artifact@v4
        with:
          name: sdist
          path: dist/*.tar.gz

  test:
    name: test ${{ matrix.os }} Python ${{ matrix.python }}
    needs: wheel
    runs-on: ${{ matrix.os }}
    strategy:
      fail-fast: false
      matrix:
        os: [ubuntu-latest, macos-14, windows-latest]
        python: ["3.11", "3.13"]
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: ${{ matrix.python }}
      - uses: actions/download-artifact@v4
        with:
          pattern: wheel-*
          path: dist
          merge-multiple: true
      - name: install the wheel built above (never a build, never another index's phri)
        shell: bash
        run: |
          python -m pip install --no-index --no-deps --find-links dist phri
          python -m pip install phri "pytest>=8" "hypothesis>=6.100"   # its dependencies
      - name: the quick job and the pure-API tests, from the installed wheel
        shell: bash
        run: |
          mkdir -p "$RUNNER_TEMP/t"
          cp tests/conftest.py tests/strategies.py tests/test_arm.py tests/test_cycle.py \
             tests/test_estimator.py tests/test_errors.py "$RUNNER_TEMP/t/"
          cd "$RUNNER_TEMP/t"
          python -c "import phri, sys; assert phri.__file__.startswith(sys.prefix), phri.__file__"
          phri reproduce --quick --out "$RUNNER_TEMP/reproduce"
          python -m pytest -q -p no:cacheprovider .

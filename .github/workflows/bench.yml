# The linter, the test suite, the smoke benchmark, and its comparison with the committed baseline results/ci-baseline/.
# The gates of `wsplan compare` are hardware-neutral by default (success, quality, collision checks to a
# solution): CI machines differ in speed from run to run, so times are reported but not gated.
name: bench

on:
  push:
    branches: [main]
  pull_request:
  workflow_dispatch:

jobs:
  bench:
    runs-on: ubuntu-latest
    timeout-minutes: 45
    env:
      MPLBACKEND: Agg
      OPENBLAS_NUM_THREADS: "1"
    steps:
      - uses: actions/checkout@v4

      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
          cache: pip
          cache-dependency-path: pyproject.toml

      - name: make lint
        run: make lint

      - name: make test
        run: make test

      - name: Smoke benchmark
        run: >-
          .venv/bin/wsplan bench --suite smoke --planners wsplan,rrtconnect --seeds 2 --budget 2
          --no-plots --quiet --out results/ci

      - name: Compare with results/ci-baseline
        run: |
          set -o pipefail
          .venv/bin/wsplan compare results/ci-baseline results/ci | tee results/ci/compare.md

      - name: Job summary
        if: always()
        run: |
          if [ -f results/ci/report.md ]; then cat results/ci/report.md >> "$GITHUB_STEP_SUMMARY"; fi
          if [ -f results/ci/compare.md ]; then
            printf '\n## Compared with results/ci-baseline\n\n' >> "$GITHUB_STEP_SUMMARY"
            cat results/ci/compare.md >> "$GITHUB_STEP_SUMMARY"
          fi

      - name: Upload the results folder
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: bench-results
          path: results/ci/
          if-no-files-found: warn

# sglab check on every push and pull request: each protocol under protocols/ is validated, then
# run on the twin of its rig (protocols/rigs/sim.yaml if there is one) with its expect: checks.
# Copy this file to .github/workflows/sglab-check.yml in the repository that keeps your protocols.
name: sglab check
on:
  push:
  pull_request:
jobs:
  check:
    runs-on: ubuntu-latest
    env:
      # What pip installs: a released version ("softgrip-lab==0.1.0"), or a git URL such as
      # "softgrip-lab @ git+https://github.com/YOUR-LAB/softgrip-lab@v0.1.0".
      SOFTGRIP_LAB: softgrip-lab
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
          cache: pip
      - run: python -m pip install "$SOFTGRIP_LAB"
      - run: sglab check protocols/ --junit report.xml
      # The JUnit file for the run's page; a test-report action (e.g. dorny/test-reporter or
      # mikepenz/action-junit-report) can also turn it into annotations.
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: sglab-check-report
          path: report.xml

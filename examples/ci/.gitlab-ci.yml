# sglab check on every pipeline: each protocol under protocols/ is validated, then run on the
# twin of its rig (protocols/rigs/sim.yaml if there is one) with its expect: checks. GitLab
# shows report.xml in the merge request's test summary. Copy this file to the root of the
# repository that keeps your protocols (or merge its job into your own .gitlab-ci.yml).
sglab-check:
  image: python:3.11-slim
  variables:
    # What pip installs: a released version ("softgrip-lab==0.1.0"), or a git URL such as
    # "softgrip-lab @ git+https://gitlab.com/YOUR-LAB/softgrip-lab.git@v0.1.0" (then add git
    # to the image: apt-get update && apt-get install -y git).
    SOFTGRIP_LAB: softgrip-lab
    PIP_CACHE_DIR: "$CI_PROJECT_DIR/.cache/pip"
  cache:
    paths:
      - .cache/pip
  script:
    - python -m pip install "$SOFTGRIP_LAB"
    - sglab check protocols/ --junit report.xml
  artifacts:
    when: always
    paths:
      - report.xml
    reports:
      junit: report.xml

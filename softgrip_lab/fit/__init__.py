"""Fitting the twin to a lab's own runs (``sglab twin fit``): the twin's contact and friction
parameters adjusted until the twin, re-running each run's trials, gives the recorded measures."""

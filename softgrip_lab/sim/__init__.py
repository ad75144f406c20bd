"""The simulated rig (digital twin): finger plant, contact, object, sensors, behind device views.

Modules: :mod:`.params` (the twin's parameters), :mod:`.world` (the world the devices share),
:mod:`.drivers` (the ``sim`` drivers), :mod:`.rendered_camera` (the ``sim_camera`` driver),
:mod:`.render` (synthetic frames). Nothing is imported with the package, so a protocol that
names twin parameters loads :mod:`.params` alone.
"""

"""ATI force/torque sensors: the Net F/T box (CAN port, RDT over UDP) and the NETCANOEM board.

Importing this package registers the ``loadcell`` drivers ``netft_can``, ``netcanoem`` and
``netft_udp``; the driver modules (and python-can) load only when a rig file uses one. Modules:
:mod:`.codec` (frames and packets), :mod:`.base` (the streaming reader), :mod:`.netft_can`,
:mod:`.netcanoem`, :mod:`.netft_udp` (drivers). The emulated sensors for tests and rehearsals
are in :mod:`softgrip_lab.testing.loadcell`. See ``docs/load-cell.md``.
"""

from softgrip_lab.devices.loadcell import factories  # noqa: F401  (registers the drivers)

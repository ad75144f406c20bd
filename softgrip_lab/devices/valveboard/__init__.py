"""The softgrip valve board: Arduino PWM valves behind a checksummed, watchdogged line protocol.

Importing this package registers the ``valves`` driver ``board``; pyserial loads only when a
port is opened. Modules: :mod:`.protocol` (CRC-8, framing, codecs), :mod:`.serial_line`
(pyserial boundary), :mod:`.driver` (:class:`~.driver.ValveBoard`), :mod:`.factory` (rig-file
keys). The emulated board (the firmware's logic in Python, its links) is in
:mod:`softgrip_lab.testing.valveboard`. See ``docs/valve-board-protocol.md``.
"""

from softgrip_lab.devices.valveboard import factory  # noqa: F401  (registers the driver)

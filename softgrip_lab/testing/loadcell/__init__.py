"""Emulated ATI sensors: :mod:`.emulators_can` (Net F/T CAN port, NETCANOEM) and
:mod:`.emulator_udp` (Net F/T RDT over UDP)."""

"""The emulated valve board: :mod:`.board` (the firmware's logic in Python), :mod:`.links` (pty
and TCP transports) and :mod:`.emulator` (:class:`~.emulator.BoardEmulator`)."""

"""Camera stand-ins for the camera driver's capture (what ``cv2.VideoCapture`` gives it)."""

from __future__ import annotations

import time


class StalledCapture:
    """An opened capture whose every read blocks for ``stall_s`` and then fails: a camera that
    enumerates but never sends a frame (a V4L2 read on it blocks, then errors)."""

    def __init__(self, stall_s: float) -> None:
        self.stall_s = stall_s
        self.reads = 0

    def isOpened(self) -> bool:  # noqa: N802 - OpenCV's name
        """True: the device opened."""
        return True

    def read(self) -> tuple[bool, None]:
        """Block, then report a failed read."""
        self.reads += 1
        time.sleep(self.stall_s)
        return False, None

    def release(self) -> None:
        """Nothing to release."""

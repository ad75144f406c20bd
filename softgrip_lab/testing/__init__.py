"""Emulators, stand-ins and test helpers: speak the real devices' documented protocols.

Never imported by the runtime packages (an import-linter contract holds this); tests, the HIL
bench and ``bench/`` scripts use it.
"""

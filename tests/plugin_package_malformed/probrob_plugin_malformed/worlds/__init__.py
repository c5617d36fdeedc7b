"""Worlds of the malformed plug-in."""

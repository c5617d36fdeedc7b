"""Exercises of the malformed plug-in."""

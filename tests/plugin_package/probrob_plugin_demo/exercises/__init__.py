"""Exercises of probrob-plugin-demo (entry point ``probrob.exercises``): one per sub-folder."""

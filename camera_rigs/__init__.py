"""The shipped camera rigs (``*.yaml``) and measured vignetting profiles (``*.json``), as package data.

No code: ``simxr_data.rig`` reads this folder; ``--rig NAME`` finds ``NAME.yaml`` here. The schema and
how to add a headset: README.md in this folder.
"""

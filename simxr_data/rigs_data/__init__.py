"""The rigs shipped with the package: exact copies of camera_rigs/*.yaml.

camera_rigs/ at the repository root is the source users read and edit; these
copies make ``load_rig("quest2")`` work in an installed package.
tests/test_rigs.py fails if a copy differs from its source.
"""

"""The methods, one folder each (configuration, model, policy, and the ``spec`` module that
registers it), and their registry: :mod:`.registry`. The teachers have theirs:
:mod:`simxr_bench.teachers.registry`."""

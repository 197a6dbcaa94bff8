"""Real-data evaluation: SimXR's protocol for real recordings (ADT shards, headset-only trajectories).

* the protocol itself (the mean body, the headset lifted to its standing head height,
  the standing reference placed under the headset) is :mod:`simxr_bench.sim.real_protocol`,
  a floor below the sensor stream, which applies it to ADT shards;
* :mod:`.mps`: an Aria MPS closed-loop trajectory as headset poses at 30 fps;
* :mod:`.headset_stream`: a headset trajectory behind the sensor-stream interface;
* :mod:`.headset_eval`: a method driven closed loop by a headset trajectory, scored
  against it (``simxr-bench eval <method> --headset-trajectory``).
"""

"""KinPoly-v (the SimXR paper's kinematic baseline): SimXR's inputs and network predict the
next frame's kinematic pose and velocity; the teacher imitator tracks each prediction in
simulation, closed loop (:mod:`.config`, :mod:`.pose`, :mod:`.model`, :mod:`.policy`)."""

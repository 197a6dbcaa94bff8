# SimXR camera rig; schema: camera_rigs/README.md (simxr-rig/1)
schema: simxr-rig/1
name: unrealego
description: >-
  UnrealEgo-style stereo body cameras: two downward-looking fisheye cameras on a short boom in front of
  the forehead (after the UnrealEgo dataset, Akada et al. ECCV 2022). Shows the rig format is not tied
  to XR tracking cameras.
source: >-
  Approximate layout, not a calibration: baseline 0.12 m, cameras 4 cm above and 8 cm in front of the
  eyes, optical axes pitched 65 deg down from forward, no toe-in. Ideal equidistant fisheye (kb4 with
  k = 0, f = 170 px at 640x480, principal point at the image centre) cut at 85 deg from the axis: a 170
  deg field of view. Headset frame origin at the eyes (CPF-like).
T_head_headset:
  translation_m: [0.09, 0.0, 0.08]
  quaternion_xyzw: [0.5, 0.5, 0.5, 0.5]
render:
  size: [640, 480]
  output_size: [160, 120]
  monochrome: true
cameras:
- label: camera-left
  model: kb4
  params: [170.0, 170.0, 319.5, 239.5, 0.0, 0.0, 0.0, 0.0]
  image_size: [640, 480]
  max_ray_angle_rad: 1.4835298641951802
  valid_radius_px: null
  T_headset_camera:
    translation_m: [0.06, 0.04, 0.08]
    quaternion_xyzw: [0.0, -0.5372996083468238, 0.8433914458128856, 0.0]
- label: camera-right
  model: kb4
  params: [170.0, 170.0, 319.5, 239.5, 0.0, 0.0, 0.0, 0.0]
  image_size: [640, 480]
  max_ray_angle_rad: 1.4835298641951802
  valid_radius_px: null
  T_headset_camera:
    translation_m: [-0.06, 0.04, 0.08]
    quaternion_xyzw: [0.0, -0.5372996083468238, 0.8433914458128856, 0.0]

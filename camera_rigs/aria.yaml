# SimXR camera rig; schema: camera_rigs/README.md (simxr-rig/1)
schema: simxr-rig/1
name: aria
description: >-
  Project Aria glasses (Gen1): the two monochrome SLAM cameras, camera-slam-left and camera-slam-right,
  with the exact factory calibration of device 1WM103600M1292 (projectaria_tools' sample calibration).
  Headset frame = CPF (central pupil frame).
source: >-
  Imported from the factory calibration JSON of device 1WM103600M1292 (projectaria_tools' sample, record 0)
  with simxr-data rig import-aria. Headset frame = CPF, T_device_cpf from Aria Gen1 CAD extrinsics for DVT-L
  (subtype from the file), as projectaria_tools defines it. Camera serials: camera-slam-left 0072510f1b0c07010700000826070001,
  camera-slam-right 0072510f1b0c07010700000819000001. Mount: CPF at the eyes of the default body, [0.09,
  0.0, 0.08] m in the Head frame.
T_head_headset:
  translation_m: [0.09, 0.0, 0.08]
  quaternion_xyzw: [0.5, 0.5, 0.5, 0.5]
render:
  size: [640, 480]
  output_size: [160, 120]
  monochrome: true
vignetting: aria_slam_vignetting.json
cameras:
- label: camera-slam-left
  model: fisheye624
  params: [241.0924812381835, 316.6383122025797, 237.0248677681421, -0.02556123097687011, 0.09847331936104091,
    -0.06750086779081803, 0.009484251398731337, 0.002331757393673257, -0.0005746307420191288, 0.001146236083742114,
    -0.001498851487358559, -0.00123337629770084, -0.0001196746852568052, 0.002285696451761395, -5.648804313856532e-05]
  image_size: [640, 480]
  max_ray_angle_rad: 1.4
  valid_radius_px: 330.0
  T_headset_camera:
    translation_m: [0.07135100000000003, 0.0023720000000000078, 0.008453999999999995]
    quaternion_xyzw: [-0.2096865073040206, 0.2447417023035325, -0.6753010941650868, 0.6634014621838322]
- label: camera-slam-right
  model: fisheye624
  params: [241.0794006560098, 317.8779842776632, 238.2045722980715, -0.02534979127436547, 0.09753838193062647,
    -0.06689939727565536, 0.009687761670493508, 0.002042581073899968, -0.0005031942332718731, 0.001744406294412929,
    -0.001044008737194999, -0.001334316595204881, -6.986144768824731e-05, 0.002315182367423934, 0.0001963854025410266]
  image_size: [640, 480]
  max_ray_angle_rad: 1.4
  valid_radius_px: 330.0
  T_headset_camera:
    translation_m: [-0.07059862457653933, 0.0012478258097218125, 0.007693227541641024]
    quaternion_xyzw: [0.2554235467536569, -0.213456289450964, -0.6652213059638927, 0.6683381167861832]

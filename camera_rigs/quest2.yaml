# SimXR camera rig; schema: camera_rigs/README.md (simxr-rig/1)
schema: simxr-rig/1
name: quest2
description: >-
  Quest 2 stand-in: the four monochrome corner tracking cameras of a Meta four-camera VR headset as published
  in the UmeTrack dataset. This is the best public stand-in, NOT an official Quest 2 calibration (none
  is public). cam0/cam3: upper pair, yawed ~60 deg outward and pitched ~28 deg up; cam1/cam2: lower pair,
  ~14 deg outward, ~44 deg down.
source: >-
  facebookresearch/UmeTrack_data raw_data/real/hand_hand/testing/user_05/recording_00.json (its headset calibration).
  Intrinsics: UmeTrack FishEye62 (fx, fy separate) written as fisheye62 [fx, fy, cx, cy, k0..k5, p0, p1]
  with UmeTrack k1..k4, k5, k6 -> k0..k5 and p1, p2 -> p0, p1. Resolution: the 636x480 images are padded
  by 2 columns on each side to 640x480, so cx = UmeTrack cx + 2 px; fx, fy, cy and the distortion are
  unchanged (projectaria's rescale with scale 1 and origin offset (-2, 0)). Validity limits (max ray angle
  1.4 rad, valid radius 330 px) are not in the UmeTrack data: they are Aria's for its SLAM cameras, the
  same 640x480 / f~240 sensor class. Extrinsics: T_headset_camera from the json (headset origin = mean
  of the four camera centres, x lateral towards cam0, y up, z forward; right-handed, so x is left as in
  CPF; the json warns the left/right assignment is not known from the data). Mount: headset origin 7.5
  cm in front of the eyes (the front plate), at eye height.
T_head_headset:
  translation_m: [0.165, 0.0, 0.08]
  quaternion_xyzw: [0.5, 0.5, 0.5, 0.5]
render:
  size: [640, 480]
  output_size: [160, 120]
  monochrome: true
cameras:
- label: cam0
  model: fisheye62
  params: [237.3129425048828, 237.508544921875, 318.8107604980469, 239.64744567871094, -0.020727500319480896,
    0.10582113265991211, -0.09265342354774475, 0.03317687660455704, -0.00663435272872448, 0.0006159384502097964,
    -0.0007341865566559136, -0.0005631177918985486]
  image_size: [640, 480]
  max_ray_angle_rad: 1.4
  valid_radius_px: 330.0
  T_headset_camera:
    translation_m: [0.07230752341502347, 0.034668482760835374, 7.942880311776778e-18]
    quaternion_xyzw: [0.34910402256379874, 0.39772729900982523, 0.8113728873661351, 0.24822049613048655]
- label: cam1
  model: fisheye62
  params: [239.01797485351562, 238.59420776367188, 319.983642578125, 238.97972106933594, -0.014557960443198681,
    0.07030686736106873, -0.02130804769694805, -0.02876545488834381, 0.017637602984905243, -0.0029199356213212013,
    0.0029881703667342663, -0.001066294964402914]
  image_size: [640, 480]
  max_ray_angle_rad: 1.4
  valid_radius_px: 330.0
  T_headset_camera:
    translation_m: [0.04823257061043566, -0.034424267397089515, 5.863203751218703e-05]
    quaternion_xyzw: [0.29634480977782696, -0.2479242904141077, 0.7438406732255016, 0.5453570874168937]
- label: cam2
  model: fisheye62
  params: [239.02806091308594, 238.89305114746094, 319.16986083984375, 241.11093139648438, -0.009674961678683758,
    0.06433038413524628, -0.020893488079309464, -0.02452152594923973, 0.014652302488684654, -0.002332136034965515,
    0.0023799962364137173, -0.0004755496047437191]
  image_size: [640, 480]
  max_ray_angle_rad: 1.4
  valid_radius_px: 330.0
  T_headset_camera:
    translation_m: [-0.047297680022511904, -0.03491269812458107, -5.863203751217566e-05]
    quaternion_xyzw: [0.24402114846703865, -0.3038562008560169, 0.5482771357354419, 0.7399440997345104]
- label: cam3
  model: fisheye62
  params: [237.69424438476562, 237.44439697265625, 318.98785400390625, 239.4285888671875, -0.023898761719465256,
    0.10527248680591583, -0.07899127900600433, 0.019078094512224197, -0.0014377891784533858, -4.634402648662217e-05,
    0.0014217153657227755, -0.000691654160618782]
  image_size: [640, 480]
  max_ray_angle_rad: 1.4
  valid_radius_px: 330.0
  T_headset_camera:
    translation_m: [-0.07324241400294723, 0.034668482760835374, 6.387448462408216e-18]
    quaternion_xyzw: [-0.39784708689009074, -0.3565654669205458, 0.24216451691000615, 0.8098982096551054]

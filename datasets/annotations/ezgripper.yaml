# SAKE EZGripper (two fingers, the second mimics the first). In the open pose the fingers point sideways
# (+y and -y, local +x) and close toward the approach direction +x (local -z). base_link only carries a long
# visual mounting rod, so the wrist region is the palm link.
hand: ezgripper
urdf: ezgripper
chirality: right
wrist:
  links: [base_link, left_ezgripper_palm_link]
  frame_link: left_ezgripper_palm_link
  forward: [0, 1, 0]
  closing: [1, 0, 0]
  region: {links: [left_ezgripper_palm_link], facing: closing, min_cos: 0.8}
digits:
  thumb:
    forward: [1, 0, 0]
    closing: [0, 0, -1]
    parts:
      proximal: [left_ezgripper_finger_L1_2]
      distal: [left_ezgripper_finger_L2_2]
      tip: {links: [extra_virtual_link_2], region: {links: [left_ezgripper_finger_L2_2], along: [0.6, 1.0]}}
  index:
    forward: [1, 0, 0]
    closing: [0, 0, -1]
    parts:
      proximal: [left_ezgripper_finger_L1_1]
      distal: [left_ezgripper_finger_L2_1]
      tip: {links: [extra_virtual_link_1], region: {links: [left_ezgripper_finger_L2_1], along: [0.6, 1.0]}}

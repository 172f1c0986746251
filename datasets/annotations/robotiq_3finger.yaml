# Robotiq 3-Finger Gripper (D(R,O) version). Fingers stand on the palm pointing +z (local +z of every finger
# link) and close toward the gripper axis (local -x). Finger A, alone on the +x side, is the thumb; B and C
# (the scissor pair) are index and middle. Forward points from the thumb toward the pair (-x).
hand: robotiq_3finger
urdf: robotiq_3finger
chirality: right
wrist:
  links: [palm_base, gripper_palm, gripper_fingerA_base]
  frame_link: gripper_palm
  forward: [-1, 0, 0]
  closing: [0, 0, 1]
  region: {links: [gripper_palm], facing: closing, min_cos: 0.8}
digits:
  thumb:
    forward: [0, 0, 1]
    closing: [-1, 0, 0]
    parts:
      metacarpal: [gripper_fingerA_prox]
      proximal: [gripper_fingerA_med]
      distal: [gripper_fingerA_dist]
      tip: {links: [extra_virtual_link_1], region: {links: [gripper_fingerA_dist], along: [0.6, 1.0]}}
  index:
    forward: [0, 0, 1]
    closing: [-1, 0, 0]
    parts:
      metacarpal: [gripper_fingerB_base]
      proximal: [gripper_fingerB_prox]
      middle: [gripper_fingerB_med]
      distal: [gripper_fingerB_dist]
      tip: {links: [extra_virtual_link_2], region: {links: [gripper_fingerB_dist], along: [0.6, 1.0]}}
  middle:
    forward: [0, 0, 1]
    closing: [-1, 0, 0]
    parts:
      metacarpal: [gripper_fingerC_base]
      proximal: [gripper_fingerC_prox]
      middle: [gripper_fingerC_med]
      distal: [gripper_fingerC_dist]
      tip: {links: [extra_virtual_link_3], region: {links: [gripper_fingerC_dist], along: [0.6, 1.0]}}

# Barrett BH8 (D(R,O) extended model). In the open pose (q = 0) fingers 1 and 2 point +y and finger 3 points -y,
# flat over the palm; they curl toward +z (the palm normal). Finger 3 has no spread joint: it is the thumb.
# Phalanx link frames: finger 1/2 point along local -x and close toward local +y; finger 3 likewise.
# No tip links: tips share the distal link's frame and take its last 40 %.
hand: barrett
urdf: barrett
chirality: right
wrist:
  links: [base_link]
  forward: [0, 1, 0]
  closing: [0, 0, 1]
  region: {facing: closing, min_cos: 0.8}
digits:
  thumb:
    forward: [-1, 0, 0]
    closing: [0, 1, 0]
    parts:
      proximal: [finger_3_med_link]
      distal: [finger_3_dist_link]
      tip: {links: [], frame_link: finger_3_dist_link, region: {links: [finger_3_dist_link], along: [0.6, 1.0]}}
  index:
    forward: [-1, 0, 0]
    closing: [0, 1, 0]
    parts:
      metacarpal: {links: [finger_1_prox_link], closing: [0, 0, 1]}
      proximal: [finger_1_med_liink]
      distal: [finger_1_dist_link]
      tip: {links: [], frame_link: finger_1_dist_link, region: {links: [finger_1_dist_link], along: [0.6, 1.0]}}
  middle:
    forward: [-1, 0, 0]
    closing: [0, 1, 0]
    parts:
      metacarpal: {links: [finger_2_prox_link], closing: [0, 0, 1]}
      proximal: [finger_2_med_link]
      distal: [finger_2_dist_link]
      tip: {links: [], frame_link: finger_2_dist_link, region: {links: [finger_2_dist_link], along: [0.6, 1.0]}}

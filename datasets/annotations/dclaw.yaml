# D'Claw (3 fingers, 3 joints each). Fingers stand on the base pointing +x (local +x of every finger link);
# the first joint of each finger is abduction. Finger 3 (alone at -y) is the thumb; forward points from it
# toward the pair (+y). Closing is toward the claw's axis: local +z for finger 1, local -z for fingers 2 and 3.
hand: dclaw
urdf: dclaw
chirality: right
wrist:
  links: [base_link]
  forward: [0, 1, 0]
  closing: [1, 0, 0]
  region: {facing: closing, min_cos: 0.8}
digits:
  thumb:
    forward: [1, 0, 0]
    closing: [0, 0, -1]
    parts:
      metacarpal: [link_f3_1]
      proximal: [link_f3_2]
      distal: [link_f3_3]
      tip: {links: [link_f3_head], region: {links: [link_f3_3], along: [0.6, 1.0]}}
  index:
    forward: [1, 0, 0]
    closing: [0, 0, 1]
    parts:
      metacarpal: [link_f1_1]
      proximal: [link_f1_2]
      distal: [link_f1_3]
      tip: {links: [link_f1_head], region: {links: [link_f1_3], along: [0.6, 1.0]}}
  middle:
    forward: [1, 0, 0]
    closing: [0, 0, -1]
    parts:
      metacarpal: [link_f2_1]
      proximal: [link_f2_2]
      distal: [link_f2_3]
      tip: {links: [link_f2_head], region: {links: [link_f2_3], along: [0.6, 1.0]}}

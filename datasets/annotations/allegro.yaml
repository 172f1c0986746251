# Allegro Hand (right). Link frames: fingers point +z; flexion about +y curls them toward +x (the palm side).
hand: allegro
urdf: allegro
chirality: right
wrist:
  links: [base_link]
  forward: [0, 0, 1]
  closing: [1, 0, 0]
  region: {facing: closing, min_cos: 0.8}
digits:
  thumb:                       # link_12 swings the thumb under the palm, link_13 twists it, 14/15 flex it
    forward: [0, 0, 1]
    closing: [1, 0, 0]
    parts:
      metacarpal: [link_12.0, link_13.0]
      proximal: [link_14.0]
      distal: [link_15.0]
      tip: {links: [link_15.0_tip], region: {facing: closing, min_cos: 0.0}}
  index:
    forward: [0, 0, 1]
    closing: [1, 0, 0]
    parts:
      metacarpal: [link_0.0]
      proximal: [link_1.0]
      middle: [link_2.0]
      distal: [link_3.0]
      tip: {links: [link_3.0_tip], region: {facing: closing, min_cos: 0.0}}
  middle:
    forward: [0, 0, 1]
    closing: [1, 0, 0]
    parts:
      metacarpal: [link_4.0]
      proximal: [link_5.0]
      middle: [link_6.0]
      distal: [link_7.0]
      tip: {links: [link_7.0_tip], region: {facing: closing, min_cos: 0.0}}
  ring:
    forward: [0, 0, 1]
    closing: [1, 0, 0]
    parts:
      metacarpal: [link_8.0]
      proximal: [link_9.0]
      middle: [link_10.0]
      distal: [link_11.0]
      tip: {links: [link_11.0_tip], region: {facing: closing, min_cos: 0.0}}

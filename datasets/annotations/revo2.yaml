# BrainCo Revo2 (right), the maker's URDF: no virtual wrist joints, package:// mesh paths, distal joints mimic
# the proximal ones. Fingers point +z and flex about +y toward +x (the palm faces +x). Tips are the touch pads,
# oriented by the distal link.
hand: revo2
urdf: data_urdf/robot/revo2/urdf/revo2_right_hand.urdf
chirality: right
wrist:
  links: [right_base_link]
  forward: [0, 0, 1]
  closing: [1, 0, 0]
  region: {facing: closing, min_cos: 0.8}
digits:
  thumb:                     # the thumb points +y; the metacarpal joint swings it toward the palm (+x),
    forward: [0, 1, 0]       # the flexion joints (one actuator + mimic) curl it toward the fingers (+z)
    closing: [0, 0, 1]
    parts:
      metacarpal: {links: [right_thumb_metacarpal_link], closing: [1, 0, 0]}
      proximal: [right_thumb_proximal_link]
      distal: [right_thumb_distal_link]
      tip: {links: [right_thumb_tip_link, right_thumb_touch_link], frame_link: right_thumb_distal_link,
            region: {links: [right_thumb_touch_link, right_thumb_distal_link], along: [0.5, 1.0]}}
  index:
    forward: [0, 0, 1]
    closing: [1, 0, 0]
    parts:
      proximal: [right_index_proximal_link]
      distal: [right_index_distal_link]
      tip: {links: [right_index_tip_link, right_index_touch_link], frame_link: right_index_distal_link,
            region: {links: [right_index_touch_link], facing: any}}
  middle:
    forward: [0, 0, 1]
    closing: [1, 0, 0]
    parts:
      proximal: [right_middle_proximal_link]
      distal: [right_middle_distal_link]
      tip: {links: [right_middle_tip_link, right_middle_touch_link], frame_link: right_middle_distal_link,
            region: {links: [right_middle_touch_link], facing: any}}
  ring:
    forward: [0, 0, 1]
    closing: [1, 0, 0]
    parts:
      proximal: [right_ring_proximal_link]
      distal: [right_ring_distal_link]
      tip: {links: [right_ring_tip_link, right_ring_touch_link], frame_link: right_ring_distal_link,
            region: {links: [right_ring_touch_link], facing: any}}
  little:
    forward: [0, 0, 1]
    closing: [1, 0, 0]
    parts:
      proximal: [right_pinky_proximal_link]
      distal: [right_pinky_distal_link]
      tip: {links: [right_pinky_tip_link, right_pinky_touch_link], frame_link: right_pinky_distal_link,
            region: {links: [right_pinky_touch_link], facing: any}}

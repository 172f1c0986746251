# XHAND1 (right). Fingers point -z and flex about +x toward +y (the palm faces +y). The thumb points +x:
# its bend joint swings it toward the palm (+y), its two flexion joints curl it toward the fingertips (-z).
# Tip links are 2 mm markers: tips take the distal surface's last 40 %.
hand: xhand
urdf: xhand
chirality: right
wrist:
  links: [right_hand_link]
  forward: [0, 0, -1]
  closing: [0, 1, 0]
  region: {facing: closing, min_cos: 0.8}
digits:
  thumb:
    forward: [1, 0, 0]
    closing: [0, 0, -1]
    parts:
      metacarpal: {links: [right_hand_thumb_bend_link], closing: [0, 1, 0]}
      proximal: [right_hand_thumb_rota_link1]
      distal: [right_hand_thumb_rota_link2]
      tip: {links: [right_hand_thumb_rota_tip], region: {links: [right_hand_thumb_rota_link2], along: [0.6, 1.0]}}
  index:
    forward: [0, 0, -1]
    closing: [0, 1, 0]
    parts:
      metacarpal: [right_hand_index_bend_link]
      proximal: [right_hand_index_rota_link1]
      distal: [right_hand_index_rota_link2]
      tip: {links: [right_hand_index_rota_tip], region: {links: [right_hand_index_rota_link2], along: [0.6, 1.0]}}
  middle:
    forward: [0, 0, -1]
    closing: [0, 1, 0]
    parts:
      proximal: [right_hand_mid_link1]
      distal: [right_hand_mid_link2]
      tip: {links: [right_hand_mid_tip], region: {links: [right_hand_mid_link2], along: [0.6, 1.0]}}
  ring:
    forward: [0, 0, -1]
    closing: [0, 1, 0]
    parts:
      proximal: [right_hand_ring_link1]
      distal: [right_hand_ring_link2]
      tip: {links: [right_hand_ring_tip], region: {links: [right_hand_ring_link2], along: [0.6, 1.0]}}
  little:
    forward: [0, 0, -1]
    closing: [0, 1, 0]
    parts:
      proximal: [right_hand_pinky_link1]
      distal: [right_hand_pinky_link2]
      tip: {links: [right_hand_pinky_tip], region: {links: [right_hand_pinky_link2], along: [0.6, 1.0]}}

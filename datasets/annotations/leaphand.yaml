# LEAP Hand (right). Fingers point +x, flex about +y toward -z (the palm faces -z). Per-link frames differ:
# mcp_joint (+y along the finger, closes +x), pip (identity), dip/fingertip (-y along the finger, close -x).
hand: leaphand
urdf: leaphand
chirality: right
wrist:
  links: [palm_lower]
  forward: [1, 0, 0]
  closing: [0, 0, -1]
  region: {facing: closing, min_cos: 0.8}
digits:
  thumb:                       # the thumb points +y; joint 12 swings it under the palm, 14/15 curl it toward +x
    parts:
      metacarpal: {links: [thumb_temp_base, thumb_pip], frame_link: thumb_pip, forward: [0, 0, -1], closing: [1, 0, 0]}
      proximal: {links: [thumb_dip], forward: [0, 1, 0], closing: [1, 0, 0]}
      distal: {links: [thumb_fingertip], forward: [0, -1, 0], closing: [-1, 0, 0]}
      tip: {links: [thumb_tip_head], forward: [0, -1, 0], closing: [-1, 0, 0],
            region: {links: [thumb_fingertip], along: [0.6, 1.0]}}
  index:
    parts:
      metacarpal: {links: [mcp_joint, pip], forward: [0, 1, 0], closing: [1, 0, 0]}
      proximal: {links: [dip], forward: [0, -1, 0], closing: [-1, 0, 0]}
      distal: {links: [fingertip], forward: [0, -1, 0], closing: [-1, 0, 0]}
      tip: {links: [index_tip_head], forward: [0, -1, 0], closing: [-1, 0, 0], region: {links: [fingertip], along: [0.6, 1.0]}}
  middle:
    parts:
      metacarpal: {links: [mcp_joint_2, pip_2], forward: [0, 1, 0], closing: [1, 0, 0]}
      proximal: {links: [dip_2], forward: [0, -1, 0], closing: [-1, 0, 0]}
      distal: {links: [fingertip_2], forward: [0, -1, 0], closing: [-1, 0, 0]}
      tip: {links: [middle_tip_head], forward: [0, -1, 0], closing: [-1, 0, 0], region: {links: [fingertip_2], along: [0.6, 1.0]}}
  ring:
    parts:
      metacarpal: {links: [mcp_joint_3, pip_3], forward: [0, 1, 0], closing: [1, 0, 0]}
      proximal: {links: [dip_3], forward: [0, -1, 0], closing: [-1, 0, 0]}
      distal: {links: [fingertip_3], forward: [0, -1, 0], closing: [-1, 0, 0]}
      tip: {links: [ring_tip_head], forward: [0, -1, 0], closing: [-1, 0, 0], region: {links: [fingertip_3], along: [0.6, 1.0]}}

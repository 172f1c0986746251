# Shadow Dexterous Hand (right). Fingers point +z and flex about +x toward -y (the palm faces -y).
# Tip links carry no geometry: tips take the distal surface's last 40 %.
hand: shadowhand
urdf: shadowhand
chirality: right
wrist:
  links: [palm]
  forward: [0, 0, 1]
  closing: [0, -1, 0]
  region: {facing: closing, min_cos: 0.8}
digits:
  thumb:                      # thumb frames: +z along the thumb; THJ4 swings it toward the palm (+x local),
    forward: [0, 0, 1]        # THJ2/THJ1 flex it across the palm (-y local)
    closing: [0, -1, 0]
    parts:
      metacarpal: {links: [thbase, thproximal], frame_link: thproximal, closing: [1, 0, 0]}
      proximal: {links: [thhub, thmiddle], frame_link: thmiddle}
      distal: [thdistal]
      tip: {links: [thtip], region: {links: [thdistal], along: [0.6, 1.0]}}
  index:
    forward: [0, 0, 1]
    closing: [0, -1, 0]
    parts:
      metacarpal: [ffknuckle]
      proximal: [ffproximal]
      middle: [ffmiddle]
      distal: [ffdistal]
      tip: {links: [fftip], region: {links: [ffdistal], along: [0.6, 1.0]}}
  middle:
    forward: [0, 0, 1]
    closing: [0, -1, 0]
    parts:
      metacarpal: [mfknuckle]
      proximal: [mfproximal]
      middle: [mfmiddle]
      distal: [mfdistal]
      tip: {links: [mftip], region: {links: [mfdistal], along: [0.6, 1.0]}}
  ring:
    forward: [0, 0, 1]
    closing: [0, -1, 0]
    parts:
      metacarpal: [rfknuckle]
      proximal: [rfproximal]
      middle: [rfmiddle]
      distal: [rfdistal]
      tip: {links: [rftip], region: {links: [rfdistal], along: [0.6, 1.0]}}
  little:
    forward: [0, 0, 1]
    closing: [0, -1, 0]
    parts:
      metacarpal: {links: [lfmetacarpal, lfknuckle], frame_link: lfknuckle}
      proximal: [lfproximal]
      middle: [lfmiddle]
      distal: [lfdistal]
      tip: {links: [lftip], region: {links: [lfdistal], along: [0.6, 1.0]}}

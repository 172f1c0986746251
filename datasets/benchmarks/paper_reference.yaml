# The FunCo-Grasp paper's own figures (Isaac Gym, 100 grasps per hand x held-out object), typed from its tables
# and text. Reference values only: `funco paper` prints them beside what `make paper` measures, labelled as the
# paper's. Hand names are the toolkit's; ApexHand is not in the data folder.
source: "FunCo-Grasp (2026): Table I (success, runtime), Table II (alignment ablations), Table III (diversity), Sec. IV-D (finger length)"

# Table I, FunCo-Grasp row: success (%) per hand on the held-out objects.
success:
  shadowhand: 93.80
  allegro: 97.20
  barrett: 86.20
  apexhand: 68.20
  xhand: 72.73
  leaphand: 80.40
  robotiq_3finger: 74.73
seen_mean: 92.40
unseen_mean: 74.02
seconds_per_grasp: 0.16   # batch 1: encoding + 20-step DDIM + IK, RTX 5880 Ada, after warm-up

# Table I, the other methods: seen mean, unseen mean (%), seconds per grasp (null: not reported).
baselines:
  - {method: "GenDexGrasp", seen: 56.77, unseen: 25.22, seconds: 18.77}
  - {method: "CEDex", seen: 88.08, unseen: 66.50, seconds: 12.52}
  - {method: "D(R,O) Grasp", seen: 85.33, unseen: 38.13, seconds: 0.75}
  - {method: "T(R,O) Grasp", seen: 91.07, unseen: 11.95, seconds: 0.21}
  - {method: "UniMorphGrasp", seen: 94.00, unseen: null, seconds: 0.45}

# Table II: the representation without functional part alignment (fpa) and/or canonical frame alignment (cfa),
# each trained from scratch on the same data; success (%) per hand and the group means.
ablations:
  - variant: full
    fpa: true
    cfa: true
    success: {shadowhand: 93.80, allegro: 97.20, barrett: 86.20, apexhand: 68.20, xhand: 72.73, leaphand: 80.40, robotiq_3finger: 74.73}
    seen_mean: 92.40
    unseen_mean: 74.02
  - variant: nofpa
    fpa: false
    cfa: true
    success: {shadowhand: 94.20, allegro: 93.00, barrett: 85.00, apexhand: 13.40, xhand: 45.20, leaphand: 9.20, robotiq_3finger: 67.80}
    seen_mean: 90.73
    unseen_mean: 33.90
  - variant: nocfa
    fpa: true
    cfa: false
    success: {shadowhand: 91.60, allegro: 92.00, barrett: 86.80, apexhand: 10.40, xhand: 17.00, leaphand: 20.20, robotiq_3finger: 30.00}
    seen_mean: 90.13
    unseen_mean: 19.40
  - variant: none
    fpa: false
    cfa: false
    success: {shadowhand: 89.80, allegro: 94.60, barrett: 87.80, apexhand: 3.00, xhand: 0.00, leaphand: 0.80, robotiq_3finger: 0.00}
    seen_mean: 90.73
    unseen_mean: 0.95

# Table III: diversity of successful grasps on the seen hands (rad).
diversity:
  ours: {shadowhand: 0.282, allegro: 0.331, barrett: 0.268, mean: 0.293}
  baselines:
    - {method: "DFC", mean: 0.474}
    - {method: "GenDexGrasp", mean: 0.398}
    - {method: "CEDex", mean: 0.512}
    - {method: "D(R,O) Grasp", mean: 0.450}
    - {method: "T(R,O) Grasp", mean: 0.401}
    - {method: "UniMorphGrasp", mean: 0.535}

# Sec. IV-D (text; the figure's points are not given): the lowest success (%) over the seen and over the unseen
# hands at a finger-length scale.
finger_scaling:
  - {scale: 1.1, seen_min: 84, unseen_min: 63}
  - {scale: 1.2, seen_min: 75, unseen_min: 60}

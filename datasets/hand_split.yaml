# The hand split of the paper's protocol (docs/annotation.md, "Seen and unseen hands"): the one place that says
# which hands the models are trained on. `seen`: the training hands (the default of `grasps --build`, `pt`, the
# report's "Seen mean"). `unseen`: the paper's held-out hands, in its table order. Any other annotated hand is
# unseen as well (a hand added by a user has never been trained on).
seen: [allegro, barrett, shadowhand]
unseen: [leaphand, xhand, robotiq_3finger, dclaw, ezgripper, revo2]

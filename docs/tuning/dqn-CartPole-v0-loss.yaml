# A follow-up for the `tuned` DQN preset on CartPole-v0 (docs/tuning.md, "The loss"): the preset's values
# with the TD loss the tutorial uses (Huber, PyTorch's SmoothL1Loss) and with the squared error, 20 runs
# each on keys no earlier search or try used (--seed 9090). The runs that fail are runs whose Q-values
# diverge past 1/(1-gamma); a Huber loss bounds the pull of each transition, so the few terminal ones
# (target 1) cannot pull an overestimated Q back down. (Run as `gymlab train ... --preset tuned --seed 9090
# [--set loss=mse]`, the same bits: tests/experiments/test_presets.py.)
#   gymlab sweep dqn CartPole-v0 --spec docs/tuning/dqn-CartPole-v0-loss.yaml --out results/tuning/dqn-CartPole-v0-loss
preset: study        # every value not named here is the study's
set:
  lr: 0.00117622
  lr_decay_updates: 40000
  gamma: 0.98673
  tau: 0.0157321
  eps_decay: 0.997763
  eps_end: 0.00210801
  grad_clip_max: 44.2411
  hidden: [128, 128]
runs: 20
episodes: 450        # the preset's budget
seed: 9090
grid:
  loss: [huber, mse]

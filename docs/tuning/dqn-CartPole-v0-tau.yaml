# A follow-up for the `tuned` DQN preset on CartPole-v0 (docs/tuning.md): the values the search
# docs/tuning/dqn-CartPole-v0-focused.yaml chose, with the learning rate's decay over 40000 updates, and
# three rates of the soft target update, 20 runs each on keys no earlier search or try used
# (--seed 5050). The runs that fail swing between ~200 and ~50 while the learning rate is still high:
# a slower target damps that. (Run as `--preset tuned --grid tau=...`, before this follow-up.)
#   gymlab sweep dqn CartPole-v0 --spec docs/tuning/dqn-CartPole-v0-tau.yaml --out results/tuning/dqn-CartPole-v0-tau
preset: study        # every value not named here is the study's
set:
  lr: 0.00117622
  lr_decay_updates: 40000
  gamma: 0.98673
  eps_decay: 0.997763
  eps_end: 0.00210801
  grad_clip_max: 44.2411
  hidden: [128, 128]
runs: 20
episodes: 450        # the preset's budget
seed: 5050
grid:
  tau: [0.0157321, 0.008, 0.004]

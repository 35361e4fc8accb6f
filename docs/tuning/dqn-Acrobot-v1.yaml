# The search that found the `tuned` DQN preset on Acrobot-v1 (docs/tuning.md):
#   gymlab sweep dqn Acrobot-v1 --spec docs/tuning/dqn-Acrobot-v1.yaml --out results/tuning/dqn-Acrobot-v1
preset: study        # every value not named here is the study's (128 hidden units in two layers)
runs: 5
episodes: 300        # the study experiment's budget; rungs of 25, 100 and 300 episodes
chunk_episodes: 25
seed: 19
random: 18
halving: 3
rungs: 3
confirm: 0
space:
  lr: log:1e-4:3e-3
  gamma: uniform:0.95:0.999
  tau: log:0.002:0.05
  eps_decay: uniform:0.99:0.9995
  eps_end: log:0.001:0.05
  grad_clip_max: log:1:100
  memory_size: choice:10000,50000

# The search that found the `tuned` DQN preset on CartPole-v0 (docs/tuning.md):
#   gymlab sweep dqn CartPole-v0 --spec docs/tuning/dqn-CartPole-v0.yaml --out results/tuning/dqn-CartPole-v0
preset: study        # every value not named here is the study's
runs: 10
episodes: 450        # rungs of 50, 150 and 450 episodes
chunk_episodes: 50
seed: 19
random: 27
halving: 3
rungs: 3
confirm: 3
set:
  hidden: [128, 128]
  batch_size: 128
space:
  lr: log:2e-4:3e-3
  gamma: uniform:0.95:0.999
  tau: log:0.002:0.05
  eps_decay: uniform:0.99:0.9995
  eps_end: log:0.001:0.05
  grad_clip_max: log:1:100
  memory_size: choice:10000,100000
  lr_decay_updates: choice:0,30000

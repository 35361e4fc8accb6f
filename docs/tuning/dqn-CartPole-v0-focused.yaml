# The second, focused search for the `tuned` DQN preset on CartPole-v0 (docs/tuning.md): around the first
# search's survivors (docs/tuning/dqn-CartPole-v0.yaml), with Double DQN, a larger memory and a longer
# learning-rate decay as options.
#   gymlab sweep dqn CartPole-v0 --spec docs/tuning/dqn-CartPole-v0-focused.yaml --out results/tuning/dqn-CartPole-v0-focused
preset: study        # every value not named here is the study's
runs: 10
episodes: 450        # rungs of 50, 150 and 450 episodes
chunk_episodes: 50
seed: 20
random: 18
halving: 3
rungs: 3
set:
  hidden: [128, 128]
  lr_decay_updates: 60000
space:
  lr: log:4e-4:2e-3
  gamma: uniform:0.96:0.99
  tau: log:0.005:0.04
  eps_decay: uniform:0.995:0.998
  eps_end: log:0.002:0.02
  grad_clip_max: log:10:100
  double_q: choice:false,true
  memory_size: choice:10000,50000

# The search that found the `tuned` REINFORCE preset on CartPole-v0 (docs/tuning.md):
#   gymlab sweep reinforce CartPole-v0 --spec docs/tuning/reinforce-CartPole-v0.yaml --out results/tuning/reinforce-CartPole-v0
preset: study        # every value not named here is the study's
runs: 10
episodes: 500        # half the study experiment's budget; rungs of 50, 150 and 500 episodes
chunk_episodes: 50
seed: 19
random: 27
halving: 3
rungs: 3
confirm: 3
space:
  lr_policy: log:5e-4:2e-2
  lr_value: log:5e-4:5e-2
  gamma: uniform:0.95:1.0
  hidden: choice:64,128

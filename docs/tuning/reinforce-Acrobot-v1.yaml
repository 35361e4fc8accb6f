# The search that found the `tuned` REINFORCE preset on Acrobot-v1 (docs/tuning.md):
#   gymlab sweep reinforce Acrobot-v1 --spec docs/tuning/reinforce-Acrobot-v1.yaml --out results/tuning/reinforce-Acrobot-v1
preset: study        # every value not named here is the study's
runs: 10
episodes: 1000       # half the study experiment's budget; rungs of 100, 300 and 1000 episodes
chunk_episodes: 50
seed: 19
random: 27
halving: 3
rungs: 3
confirm: 2
space:
  lr_policy: log:5e-4:2e-2
  lr_value: log:5e-4:5e-2
  gamma: uniform:0.95:1.0
  hidden: choice:64,128

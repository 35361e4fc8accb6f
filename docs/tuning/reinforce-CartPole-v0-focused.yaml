# The second, focused search for the `tuned` REINFORCE preset on CartPole-v0 (docs/tuning.md): the first
# search (docs/tuning/reinforce-CartPole-v0.yaml) found fast cells whose late episodes dip (15/20 confirm
# runs end at >= 195); this one looks for steady ones, with 20 runs per cell and a longer budget.
#   gymlab sweep reinforce CartPole-v0 --spec docs/tuning/reinforce-CartPole-v0-focused.yaml --out results/tuning/reinforce-CartPole-v0-focused
preset: study        # every value not named here is the study's
runs: 20
episodes: 800        # rungs of 50, 250 and 800 episodes
chunk_episodes: 50
seed: 20
random: 27
halving: 3
rungs: 3
confirm: 3
space:
  lr_policy: log:1.5e-3:1e-2
  lr_value: log:5e-3:5e-2
  gamma: uniform:0.98:0.999
  hidden: choice:64,128

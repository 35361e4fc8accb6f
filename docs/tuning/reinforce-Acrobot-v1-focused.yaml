# The second, focused search for the `tuned` REINFORCE preset on Acrobot-v1 (docs/tuning.md). The first
# search (docs/tuning/reinforce-Acrobot-v1.yaml) ranked by IQM, which ignores the quarter of runs that
# never reach the goal (every episode 500 steps); this one ranks by the mean, which counts them, and
# tries wider networks and the policy gradient without the gamma^t factor.
#   gymlab sweep reinforce Acrobot-v1 --spec docs/tuning/reinforce-Acrobot-v1-focused.yaml --out results/tuning/reinforce-Acrobot-v1-focused
preset: study        # every value not named here is the study's
runs: 10
episodes: 1000       # half the study experiment's budget; rungs of 100, 300 and 1000 episodes
chunk_episodes: 50
seed: 20
random: 27
halving: 3
rungs: 3
confirm: 3
rank_by: mean
space:
  lr_policy: log:2e-3:1.2e-2
  lr_value: log:5e-3:5e-2
  gamma: uniform:0.99:1.0
  hidden: choice:128,256
  discount_policy_gradient: choice:true,false

# The third step for the `tuned` REINFORCE preset on Acrobot-v1 (docs/tuning.md): the first search's
# confirmed best (docs/tuning/reinforce-Acrobot-v1.yaml) with an entropy bonus of several weights, 20 runs
# each on the keys where that cell did worst (--seed 77: 13/20 solve). The runs that fail never reach the
# goal once (every episode 500 steps): the bonus keeps the policy from becoming deterministic first.
#   gymlab sweep reinforce Acrobot-v1 --spec docs/tuning/reinforce-Acrobot-v1-entropy.yaml --out results/tuning/reinforce-Acrobot-v1-entropy
preset: study        # every value not named here is the study's
set:
  lr_policy: 0.00752969
  lr_value: 0.0252835
  gamma: 0.995031
  hidden: [64]
runs: 20
episodes: 2000       # the study experiment's budget
seed: 77
grid:
  entropy_coef: [0.0, 0.01, 0.05, 0.1, 0.2, 0.4]

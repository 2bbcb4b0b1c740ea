# Published scores at 1,000,000 steps, each with its protocol, for the MuJoCo comparison's
# report to print beside pgn's (docs/preregistration/mujoco_1m.yaml). None of them is on v5,
# none is on this machine, and their evaluations differ from ours (32 episodes of the
# stochastic policy, shared resets, the run's last policy): they are context, not tests.
sources:
  zoo_benchmark:
    what: rl-baselines3-zoo benchmark.md (commit 22e3ff2450fd92033f7f032915e1f64894a09584)
    protocol: one trained agent per environment (v3), the zoo's tuned hyperparameters with
      VecNormalize, deterministic policy, about 150,000 evaluation steps; mean and s.d. over
      the evaluation episodes of that one agent ("not a quantitative benchmark", its own words)
  sb3_contrib_docs:
    what: sb3-contrib docs/modules/trpo.md, "Results"
    protocol: 1M steps on v3 (MuJoCo 2.1.0), 3 seeds, the zoo's hyperparameters; mean +/- s.d.
  tianshou:
    what: tianshou examples/mujoco/README.md, "Tianshou (1M)" column
    protocol: 1M steps on v3, 10 seeds, Tianshou's own hyperparameters; mean +/- s.d. over seeds
  openai_baselines:
    what: the OpenAI Baselines column of tianshou examples/mujoco/README.md (benchmarks_mujoco1M)
    protocol: 1M steps, read from plots ("~"), seeds as Baselines ran them
scores:
  TRPO:
    Hopper:
      zoo_benchmark: [3618.386, 356.768]
      sb3_contrib_docs: [3372, 215]
      tianshou: [2046.0, 1037.9]
      openai_baselines: [2200, null]
    Walker2d:
      zoo_benchmark: [4933.148, 1452.538]
      sb3_contrib_docs: [4502, 234]
      tianshou: [3826.7, 782.7]
      openai_baselines: [2350, null]
    HalfCheetah:
      zoo_benchmark: [1785.476, 68.672]
      sb3_contrib_docs: [1803, 46]
      tianshou: [4471.2, 804.9]
      openai_baselines: [1350, null]
  PPO:
    Hopper:
      zoo_benchmark: [2410.435, 10.026]
      tianshou: [2609.3, 700.8]
      openai_baselines: [2400, null]
    Walker2d:
      zoo_benchmark: [3478.798, 821.708]
      tianshou: [3588.5, 756.6]
      openai_baselines: [3510, null]
    HalfCheetah:
      zoo_benchmark: [5819.099, 663.530]
      tianshou: [5783.9, 1244.0]
      openai_baselines: [1700, null]

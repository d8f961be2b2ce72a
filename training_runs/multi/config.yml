!!python/object/apply:collections.OrderedDict
- - - batch_size
    - 9600
  - - callback
    - - sb3_gaits.callbacks.GaitMonitorCallback
      - sb3_gaits.callbacks.TrainingProgressCallback
  - - clip_range
    - 0.2
  - - ent_coef
    - 0.0
  - - env_kwargs
    - foot_force_scale: 100.0
      physics_dt: 520Hz
  - - gae_lambda
    - 0.95
  - - gamma
    - 0.99
  - - learning_rate
    - 0.0001
  - - max_grad_norm
    - 0.5
  - - max_trajectory_length
    - 300
  - - mirror_coef
    - 0.4
  - - n_envs
    - 2
  - - n_epochs
    - 4
  - - n_steps
    - 25000
  - - n_timesteps
    - 150000000.0
  - - normalize
    - dict(norm_obs=True, norm_reward=False)
  - - policy
    - PDGainLstmPolicy
  - - policy_kwargs
    - dict(optimizer_kwargs=dict(eps=1e-6))
  - - schedule
    - - env_kwargs:
          speed_error_scale: 1.25
          weights:
            bipedal: 1.5
            cmd: 1.0
        from: 0
        why: 'the hop run''s final weights (R_cmd 1.0, E[R_bipedal] 1.5): with the
          walk''s R_cmd 3.0 the gait terms would weigh too little for the policy to
          leave its walk; the walk''s last speed kernel (1.25 m/s)'
      - env_kwargs:
          multi_gait_kwargs:
            offset_probs:
            - 0.45
            - 0.35
            - 0.2
        from: 7000000
        why: 'more hop draws (hop 0.31 -> 0.40 of the drawn gaits, taken from the
          offsets between walk and hop: the gallop family 0.23 -> 0.13, walk and run
          unchanged): from 1.5M to 6.75M the hop''s training contact agreement stayed
          at 0.50 to 0.52, what alternating feet score, while walk rose to 0.87, run
          to 0.76 and gallop to 0.69'
      - env_kwargs:
          weights:
            bipedal: 1.5
            cmd: 0.5
        from: 12250000
        why: 'R_cmd 1.0 -> 0.5 (E[R_bipedal] 1.5 over it, three times instead of 1.5):
          under the hop command the policy kept both feet loaded (swing-phase force
          150-165 N against 180 N in stance, duty 0.7 against about 0.5) and its agreement
          stayed at 0.55-0.58 from 10.5M to 12.1M; the single-gait hop run stood and
          walked the same way at R_cmd 1.0 and began to hop once R_cmd was lowered
          (docs/training/hop.md). Run (no flight: a fast walk) and gallop (0.70) are
          short on the gait terms as well'
  - - target_kl
    - 0.02
  - - trajectories_per_batch
    - 32
  - - vf_coef
    - 0.5

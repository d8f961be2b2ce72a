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
          foot_force_exponent: 2.0
          speed_error_scale: 1.25
          weights:
            bipedal: 1.5
            cmd: 1.0
        from: 0
        why: 'the hop run''s final weights (R_cmd 1.0, E[R_bipedal] 1.5): with the
          walk''s R_cmd 3.0 the gait terms would weigh too little for the policy to
          leave its walk; the walk''s last speed kernel (1.25 m/s); the Appendix''s
          squared force kernel, the default, stated so that stage 13 ramps from it'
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
      - env_kwargs:
          omega_scaled:
          - foot_force
        from: 21250000
        why: 'standing held still: omega ~ 0 switches the feet and the pelvis speed
          off in the standing region (the Appendix), which leaves stillness to the
          standing cost, and in training that cost is saturated (||a_t - a_{t-1}||
          is about 2.6 under the exploration noise, so q_standing_cost = 0.99 whatever
          the robot does). Standing''s training agreement stayed at 0.72-0.75 from
          1.5M to 21M, and at 20.5M a commanded stand drifted at 0.10 m/s with each
          foot down 91-94% of the time. From here the foot speed and the pelvis speed
          keep their weight when standing (its command is zero); the force does not,
          so the short swing of a standing gait asks no lift. Locomotion (omega ~
          1) is unchanged'
      - env_kwargs:
          weights:
            bipedal: 1.5
            cmd: 1.0
        from: 27500000
        until: 31500000
        why: 'R_cmd back up, 0.5 -> 1.0 over 4M samples, now that the hop has formed
          (a flight in 96-97% of its cycles at 27.5M, 72-87% at 20.5M): under R_cmd
          0.5 the speed errors grew at every bar speed, walk''s at 1.5 m/s from 0.19
          (9.0M) to 0.28 (20.5M) and 0.39 m/s (27.5M), run''s at 2.0 m/s to 0.55,
          and the hop kept its 0.23 m/s drift under a zero command. The single-gait
          hop took the same path (R_cmd 0.3 until its gait formed, then 1.0); a ramp,
          so the gait terms are not outweighed at once'
      - env_kwargs:
          weights:
            bipedal: 1.5
            cmd: 2.0
        from: 32000000
        until: 36000000
        why: 'R_cmd 1.0 -> 2.0 over 4M samples: every moving gait ran slow at 31.5M,
          at about two thirds of its command (walk 0.32 / 0.64 / 1.00 m/s under 0.5
          / 1.0 / 1.5, gallop 0.37 / 0.67 under 0.5 / 1.0, run 1.18 / 1.45 under 1.5
          / 2.0, hop 0.39 under 0.5), and held that speed once up to it (walk under
          1.0: 0.55 to 0.73 m/s from the second second on, where the shipped walk
          agent holds 0.95 to 1.00 in its own env, same seeds). The training walk''s
          speed per commanded speed fell from 0.78 (12M) to 0.55 (31M), through stage
          4''s ramp as well: at R_cmd 1.0 a slower gait still pays. The walk agent
          met its speed bar with R_cmd 3.0 over E[R_bipedal] 0.4'
      - env_kwargs:
          multi_gait_kwargs:
            forward_speeds:
              hop:
              - -0.5
              - 1.0
        from: 36250000
        why: 'a third of the hop commands backwards (vx ~ U[-0.5, 1.0] for the hop
          family, U[0, 1.0] before): under a zero command the hop has drifted forward
          at 0.23 to 0.27 m/s since 20.5M, and R_cmd 2.0 did not move that (0.25 at
          31.5M, 0.27 at 36.0M) while it brought every other gait closer to its command
          (walk 0.41 / 0.83 / 1.23 m/s under 0.5 / 1.0 / 1.5 at 36.0M, 0.32 / 0.64
          / 1.00 at 31.5M). The single-gait hop''s drift came down from 0.27 to 0.14
          m/s the same way'
      - env_kwargs:
          multi_gait_kwargs:
            swing_ranges:
              run:
              - 0.55
              - 0.75
        from: 38750000
        why: 'the run family''s swing ratios U[0.55, 0.75] instead of U[0.5, 0.7]
          (flight in 10% to 50% of each cycle asked, 0 to 40% before; the run preset''s
          0.6 inside): running faster did not bring the flight. At 31.5M the run had
          a flight in 29-34% of its cycles at 1.18 / 1.45 m/s, at 36.0M in 24-30%
          at 1.35 / 1.64 m/s, where the bar asks 90%; its duty stayed at 0.50-0.51
          against the 0.4 commanded, a stance that begins early and ends late (Fig.
          5 at 29.5M)'
      - env_kwargs:
          multi_gait_kwargs:
            offset_probs:
            - 0.4
            - 0.3
            - 0.3
        from: 42500000
        why: 'more gallop draws (offset_probs 0.4 / 0.3 / 0.3: the gallop family 0.13
          -> 0.20 of the drawn gaits, hop 0.40 -> 0.36, walk and run 0.32 -> 0.29):
          the gallop''s offset has stayed at 0.59 to 0.62 against the preset''s 0.75
          in every evaluation since 27.5M (0.62 / 0.61 at 42.0M), its left-foot agreement
          at 0.79-0.82 against 0.85, while its draws spread over offsets 0.05 to 0.45
          of a cycle around the preset''s 0.25 and stage 1 had cut the family to 0.13
          to give the hop more'
      - env_kwargs:
          multi_gait_kwargs:
            gallop_offset_range:
            - 0.15
            - 0.35
            swing_ranges:
              gallop:
              - 0.4
              - 0.6
        from: 48250000
        why: 'the gallop''s draws gathered around its preset (offsets U[0.15, 0.35]
          instead of U[0, 0.5], swings U[0.4, 0.6] instead of U[0.35, 0.7]; a quarter
          of them within 0.05 of both the preset''s offset and swing, 7% before; the
          family 0.20 -> 0.25 of the drawn gaits, since the draws near 0 and 0.5 that
          counted as hops, walks and runs are gone: hop 0.36 -> 0.34, run 0.16 ->
          0.15, walk 0.12 -> 0.11, over 20,000 draws): stage 8''s larger share left
          the offset where it was (0.61 / 0.61 at 48.0M against 0.75, 0.59 to 0.62
          since 27.5M), and the policy does follow the offset it is given, short of
          it by the most at the preset: at 46.0M theta_right 0.15 / 0.25 / 0.35 was
          galloped at 0.23-0.26 / 0.38-0.40 / 0.42-0.43 (2 episodes each at 0.5 and
          1.0 m/s). The right foot''s duty, 0.61 against 0.5 at 0.5 m/s, fails as
          well'
      - env_kwargs:
          foot_force_scale: 150.0
        from: 52500000
        until: 54500000
        why: 'the swing-force scale ramped 100 N -> 150 N (q_frc = 1 - exp(-(|f| /
          scale)^2)), so a swing foot under load pays in proportion to its load: the
          run, the hop and the gallop keep their feet down too long (duty 0.48-0.50
          against the run''s 0.4 at 51.0M, the hop''s 0.55-0.64 against 0.5, the gallop''s
          right foot 0.59-0.61 against 0.5; the run''s flight in 60% / 20% of cycles
          at 1.5 / 2.0 m/s, 2 episodes each; lift-off 0.05-0.12 of a cycle late in
          Fig. 5 at 48.0M), and that cost is paid at loads where the kernel is flat:
          at 51.0M 78% of the run''s swing-force cost (54% of the hop''s) came from
          the 9% of its commanded-swing steps with a foot over 150 N, where a 100
          N scale charges 0.89 to 1.0 whatever the load. At 150 N unloading 200 N
          to 150 N saves 0.20 (0.09 at 100 N); a 36 N walking swing foot''s cost falls
          from 0.12 to 0.06'
      - env_kwargs:
          weights:
            bipedal: 1.5
            cmd: 3.0
        from: 57750000
        until: 59750000
        why: 'R_cmd ramped 2.0 -> 3.0 (E[R_bipedal] 1.5 kept), the walk agent''s own
          R_cmd: the speed errors have stood still for 15M samples under R_cmd 2.0
          (walk at 1.5 m/s 0.218 / 0.220 / 0.207 / 0.220 at 42.0M / 45.75M / 48.0M
          / 57.25M against the bar''s 0.15; the run 0.22 / 0.29 at 1.5 / 2.0 m/s at
          57.25M), while stage 10 moved the feet (the run''s flight in 83% / 65% of
          cycles, 48% / 31% at 48.0M). Per second from rest at 57.25M (3 episodes
          per speed) most of the error is the start: the walk under 1.5 m/s reaches
          1.23-1.43 m/s in its second second and holds within 0.09-0.12 of the command
          from the third, the shipped walk agent (R_cmd 3.0) 1.50-1.58 and 0.05-0.07;
          the run under 2.0 m/s averages 0.48-0.61 m/s in its first second (error
          1.39-1.52 there, 0.14-0.15 of the 10-s mean) and holds within 0.08-0.14
          from the fourth'
      - from: 66500000
        hyperparams:
          learning_rate: 5.0e-05
        why: 'learning rate 1e-4 -> 5e-5, the rate of both shipped agents'' last stages
          (the walk met its bar there, the hop came to 15 of 16 criteria from 20M
          on at it): from 63.5M to 66.5M the contact agreement fell while the speeds
          held (5 episodes per speed): the walk at 1.5 m/s 0.895 / 0.877 -> 0.888
          / 0.852 (error 0.189 -> 0.186), the gallop''s left foot at 1.0 m/s 0.852
          -> 0.820, the hop under a zero command 0.830 / 0.815 -> 0.768 / 0.771 (drift
          0.152 -> 0.100); in training, in 1.5M bins from 57M to 66.5M, the agreement
          drifted down (all 0.842 -> 0.833, walk 0.884 -> 0.867, run 0.834 -> 0.814)
          or stood still (hop 0.73-0.75, gallop 0.83-0.84)'
      - env_kwargs:
          foot_force_exponent: 1.0
        from: 73000000
        until: 75000000
        why: 'q_frc linear in the force instead of squared (foot_force_exponent 2
          -> 1 over 2M samples, the scale kept at 150 N), the kernel of the authors''
          later code: the hop under a zero command lifts late and lands early and
          lightly, and the squared kernel barely charges a light load. At 72.5M (3
          episodes from rest) 48% of its commanded-swing steps had a foot in contact
          (over 20 N), 38% at 20-150 N; in the second half of the swing 25% to 92%
          of the steps were in contact, at a mean 26-76 N; at 50 N the squared kernel
          charges 0.11 (linear 0.28), at the 20 N that counts as contact 0.02 (0.12).
          Its bar agreement was 0.77-0.83 from 63.5M to 72.0M (bar 0.9), its duty
          0.71 against 0.5 at 72.0M, its training agreement 0.73-0.75 from 57M to
          71.5M. The linear kernel keeps a slope at heavy loads as well (350 N: 0.90
          against 0.996), where the run''s early and late contacts are (a mean 347-385
          N)'
      - env_kwargs:
          multi_gait_kwargs:
            period_range:
            - 0.5
            - 0.7
        from: 77000000
        why: 'cycle periods drawn from U[0.5, 0.7] s instead of U[0.6, 0.8], centred
          on the presets'' 0.6 s, where the bars are judged: at 76.0M the policy''s
          feet lag its clock at the short end of the range it trains on and lead it
          at the long end, and it keeps the schedule best in the middle. Under the
          walk at 1.0 m/s (3 episodes from rest per period) the share of steps in
          contact over the first / second half of each commanded swing (a late lift-off
          / an early touchdown) was 0.26 / 0.00 at 0.6 s, 0.16 / 0.08 at 0.7 s and
          0.03 / 0.25 at 0.8 s, its agreement 0.932 / 0.902, 0.949 / 0.948 and 0.929
          / 0.956. At 0.7 s against 0.6 s: the walk at 1.5 m/s 0.949 / 0.948 against
          0.913 / 0.884, the gallop at 1.0 m/s 0.934 / 0.882 against 0.872 / 0.912,
          the hop at 0.5 m/s 0.928 / 0.899 against 0.864 / 0.862. At 0.5 s nothing
          fell (walk, run, hop and gallop, 3 episodes each), the lag larger (first
          halves 0.19-0.49). The multi-gait env''s standing preset moved from 0.8
          s to 0.6 s with it, so that every preset lies in the drawn range: at 76.0M
          standing held still alike at 0.5, 0.6 and 0.8 s (0.021 / 0.021 / 0.020 m/s,
          both feet down throughout, 5 episodes each)'
      - env_kwargs:
          multi_gait_kwargs:
            zero_command_probs:
              hop: 0.5
        from: 86500000
        why: 'half the hops commanded in place (zero_command_probs {hop: 0.5}), the
          share the single-gait hop met its bar under a zero command with (docs/training/hop.md:
          12 of 16 criteria with a tenth of its commands zero, 13 with a quarter,
          13 to 16 with a half, all 16 6.75M samples on). Here a hop was 34% of the
          draws and a tenth of those were zero, 3.4% of all. The hop under a zero
          command was the one gait not moving under stage 14: bar agreement 0.821
          / 0.837 at 80.0M, 0.80 / 0.80 at 83.0M, 0.807 / 0.804 at 85.0M (bar 0.9),
          duty 0.68-0.70 against 0.5, 1.29-1.41 touchdowns a cycle; the hop''s training
          agreement 0.751-0.766 in every 1M bin from 77M to 86M. At 85.0M (3 episodes
          from rest) a foot was down in 37% / 40% of its commanded-swing steps, lightly
          (median 82 / 61 N against 366 / 370 N in stance), where the run''s and the
          gallop''s right foot''s swing contacts bear their weight (median 193-411
          N)'
      - env_kwargs:
          multi_gait_kwargs:
            family_weights:
              hop:
                bipedal: 3.0
                cmd: 3.0
        from: 100000000
        why: 'the hop family''s gait terms doubled, E[R_bipedal] 1.5 -> 3.0 for the
          hop alone (family_weights): the hop under a zero command has not moved since
          77M (bar agreement 0.76-0.85 and duty 0.65-0.74 against 0.5 from 80.0M to
          100.0M; the hop''s training agreement 0.751-0.773 in every 1M bin from 77M
          to 100M), though this reward prefers the single-gait hop''s gait to it.
          Scored by it at 100.0M (docs/training/scripts/reward_of_gait.py, 5 episodes
          of 10 s from rest, randomization on), the shipped hop agent earns 0.785
          a step in place and 0.777 at 0.5 m/s, this policy 0.742 and 0.694; in place
          most of the gap is the swing feet''s force (0.062 against 0.125), at 0.5
          m/s the forward speed''s term (0.049 against 0.124). With the hop''s E[R_bipedal]
          at 3.0 the gaps widen to 0.098 in place and 0.087 at 0.5 m/s. The single-gait
          hop''s own weights (R_cmd 1.0) would widen the gap in place only to 0.051
          and narrow it at 0.5 m/s to 0.030, where the hop''s speed error (0.168)
          fails the bar'
      - env_kwargs:
          multi_gait_kwargs:
            family_weights:
              run:
                cmd: 4.5
              walk:
                cmd: 4.5
        from: 105000000
        why: 'R_cmd 3.0 -> 4.5 for the walk and the run alone (family_weights), the
          next step of the line that took the walk agent to its bar (R_cmd 2.0 ->
          3.0 with the speed error scale 1.0 -> 1.25) and that moved these speeds
          in stage 11: the two speed errors that fail their bars stand still, the
          walk''s at 1.5 m/s 0.166-0.174 at every bar evaluation from 89.0M to 105.0M
          (bar 0.15), the run''s at 2.0 m/s 0.241-0.259 from 76.0M (bar 0.2). Per
          second from rest at 103.0M (docs/training/scripts/speed_trace.py, 5 episodes):
          the walk at 1.5 m/s loses 0.091-0.103 in its first 2 s, as the shipped walk
          agent does (0.090-0.107), but then sits 0.006-0.112 off the command on average
          (the walk agent 0.014-0.058) and swings 0.070-0.078 about its own mean within
          a stride (0.048-0.057); the run at 2.0 m/s loses 0.132-0.170 in its first
          2 s and then sits 0.034-0.179 off the command, slower on the slippery draws
          (at 95.25M, 20 episodes: settled speed 1.77-2.08 m/s, correlated 0.63 with
          the friction, the stance feet''s speed cost twice as large below a friction
          of 0.6)'
      - env_kwargs:
          multi_gait_kwargs:
            offset_probs:
            - 0.4
            - 0.35
            - 0.25
            stand_prob: 0.1
        from: 127000000
        why: more of the draws to the walk and the run, the two families whose speed
          errors fail their bars and have stopped moving, taken from the standing
          and the gallop, which meet theirs (offset_probs [0.4, 0.3, 0.3] -> [0.4,
          0.35, 0.25], stand_prob 0.15 -> 0.1; of 40,000 draws the walk's share 0.112
          -> 0.138, the run's 0.146 -> 0.180, the hop's 0.339 -> 0.359, the gallop's
          0.254 -> 0.222, standing's 0.150 -> 0.100). Under stage 17 the walk's error
          at 1.5 m/s was 0.158-0.169 at every bar evaluation from 110.0M to 126.5M
          (bar 0.15) and the run's at 2.0 m/s 0.216-0.224 (bar 0.2), after 0.241-0.259
          before it; in training, the walk's and the run's mean speed errors in every
          1M bin from 105M to 127M were 0.276-0.354 and 0.450-0.556 with no trend.
          The reward prefers the shipped walk agent's walk at 1.5 m/s to this policy's
          (0.550 a step against 0.531 at 114.0M, docs/training/scripts/reward_of_gait.py),
          a walk the policy has not found. Standing met its bar wherever it was measured
          from 116.0M on (0.023 m/s at 116.0M, 0.015 at 124.0M; bar 0.05), the gallop
          at every evaluation from 116.0M to 126.5M
      - env_kwargs:
          multi_gait_kwargs:
            family_weights:
              hop:
                cmd: 4.5
        from: 146000000
        why: 'R_cmd 3.0 -> 4.5 for the hop as well (family_weights), as stage 17 did
          for the walk and the run: the hop''s speed follows its command at about
          half the gain, and less so with every evaluation. At 0.5 m/s its mean speed
          in the bar''s episodes fell from 0.38-0.45 m/s (108.0M-121.0M) to 0.31-0.35
          (136.0M-144.0M), the error from 0.065-0.126 to 0.148-0.193 (bar 0.15), while
          under a zero command it drifts forward at 0.06-0.10 m/s. At 144.0M the hop
          at 0.5 m/s settles below the command on every draw, 0.28-0.44 m/s over 10
          episodes (docs/training/scripts/speed_trace.py: bias 0.078-0.218, start
          0.024-0.047, in-stride 0.024-0.044). The reward prefers the shipped hop
          agent''s hop at 0.5 m/s to this policy''s (docs/training/scripts/reward_of_gait.py,
          5 episodes: 0.691 a step against 0.642, the forward speed''s term 0.049
          against 0.124, as at 100.0M), a hop the policy has not found; with R_cmd
          at 4.5 the gap widens from 0.050 to 0.086 at 0.5 m/s and from 0.036 to 0.040
          in place. Under stage 17 the same change moved the run''s error at 2.0 m/s
          from 0.241-0.259 to 0.216-0.224. Stage 18''s draws stay'
      - env_kwargs:
          multi_gait_kwargs:
            family_weights:
              hop:
                cmd: 3.0
        from: 154000000
        why: 'R_cmd back to 3.0 for the hop (stage 19 undone; stage 18''s draws and
          the walk''s and the run''s 4.5 stay): under 4.5 the hop in place bought
          stillness with a shorter flight. At the bar (5 episodes from rest) its left
          foot''s agreement was 0.828 / 0.831 / 0.827 / 0.825 at 148.0M / 150.0M /
          152.0M / 154.0M against 0.901 / 0.890 / 0.871 at 140.0M / 142.0M / 144.0M,
          its duty 0.666-0.672 against 0.595-0.615, its contact in the first and the
          last half of swing (a late lift-off, an early landing) 0.29-0.43 and 0.29-0.42
          against 0.20-0.28 and 0.15-0.22, while its drift fell from 0.06-0.08 to
          0.04-0.06 m/s. The hop at 0.5 m/s gained little and did not hold it: 0.32
          / 0.40 / 0.34 / 0.37 m/s (error 0.178 / 0.108 / 0.158 / 0.132, bar 0.15)
          against 0.31-0.35 m/s at 136.0M-144.0M; in training the hop''s speed error
          per 2M samples was 0.244-0.261 from 146.0M to 154.0M against 0.257-0.269
          from 138.0M to 146.0M, its duty error 0.181-0.191 against 0.177-0.186'
      - env_kwargs:
          multi_gait_kwargs:
            swing_ranges:
              hop:
              - 0.4
              - 0.6
        from: 164500000
        why: 'the hop''s swing ratios drawn from U[0.4, 0.6] instead of the whole
          U[0.4, 0.7] (swing_ranges), as stage 9 did for the gallop: half of the hop''s
          draws within 0.05 of the preset''s 0.5 instead of a third. The hop in place,
          the one hop that fails its bar, keeps its schedule worse the longer the
          swing it is given, and a third of its draws lie where it keeps it worst.
          At 164.0M (20 episodes from rest, seeds 100-119, period 0.6 s) its agreement
          L / R was 0.846 / 0.885 at a swing of 0.4, 0.849 / 0.879 at 0.5, 0.819 /
          0.844 at 0.6 and 0.753 / 0.768 at 0.7 (bar 0.9), its drift 0.09 m/s at 0.5
          and 0.13 at 0.7; at every swing it lands early (contact in the last half
          of the swing 0.47 to 0.53 at 0.4, 0.30 / 0.33 at 0.5), its flight about
          three quarters of the swing it is given. The hop at 0.5 m/s keeps it at
          0.956 / 0.954 at 0.5 and 0.892 / 0.900 at 0.6. The shipped hop agent, trained
          at 0.5 alone, scores 0.869 / 0.939 in place on the same episodes, and this
          reward prefers its hop to this policy''s (10 episodes: 0.690 a step against
          0.659, the swing feet''s force 0.134 against 0.168)'
  - - target_kl
    - 0.02
  - - trajectories_per_batch
    - 32
  - - vf_coef
    - 0.5

# IAPF-MVVO+ (docs/ablation.md): the paper's hybrid with a rule for each of
# its measured weaknesses; PlusConfig and VOConfig hold each rule's
# parameters and the reason for each default. Switch a rule off for the
# ablation, e.g. planner.plus.speed_rule=force or planner.vo.goal_truncation=false.
defaults:
  - base_iapf_mvvo_plus

name: iapf_mvvo_plus
vo:
  goal_truncation: true   # rule 1: cones cut where a collision would come after the goal
  # [s] rule 2: moving discs out of reach within 2 s are left out (DWA's
  # rollout horizon); static cones stay untruncated
  moving_horizon: 2.0
  # [m] rule 7: moving discs 0.1 m larger in every decision, which covers the
  # 0.08 m a 0.4 m/s disc turning towards the robot closes while the robot
  # accelerates away (VOConfig.moving_margin)
  moving_margin: 0.1
hybrid:
  # [s] IAPF -> MVVO when the field's command would collide within 4 s: with
  # the speed rule's 2 s, MVVO takes over wherever the field slows for an
  # obstacle ahead, and discs converging on the robot are met in MVVO early
  # enough to keep out of their way (1 s let blind crowds corner it)
  safety_horizon: 4.0

# IAPF-MVVO+ (docs/ablation.md): the paper's hybrid with a rule for each of
# its measured weaknesses; PlusConfig and VOConfig hold each rule's
# parameters and the reason for each default. Switch a rule off for the
# ablation, e.g. planner.plus.speed_rule=force or planner.vo.goal_truncation=false.
defaults:
  - base_iapf_mvvo_plus

name: iapf_mvvo_plus
vo:
  goal_truncation: true   # rule 1: cones cut where a collision would come after the goal
  # [s] rule 2: moving discs out of reach within 3.5 s are left out; static
  # cones stay untruncated. The knee of the design seeds (docs/ablation.md):
  # longer keeps the robot waiting for discs it would outrun (crossing's
  # median time ratio 1.13 at 3.5 s, 1.27 at 4 s, 1.35 at 6 s); shorter lets
  # a converging crowd close in before MV sees it (among 10 blind agents,
  # 8 collisions of 100 at 2 s, 1 at 3.5 s)
  moving_horizon: 3.5
  # [m] rule 7: moving discs 0.1 m larger in every decision, which covers the
  # 0.08 m a 0.4 m/s disc turning towards the robot closes while the robot
  # accelerates away (VOConfig.moving_margin)
  moving_margin: 0.1
hybrid:
  # [s] IAPF -> MVVO when the field's command would collide within 8 s, and
  # back only once it would not: a disc up to 7 m away on a collision course
  # with it (closing at up to 0.9 m/s) keeps the robot in MVVO, the faster
  # mode, which also keeps out of the way of a crowd that the field drives
  # into. Against 4 s (docs/ablation.md): traps' median time ratio 1.14 ->
  # 1.04 on the design seeds, and among 8 blind agents 5 collisions of 100
  # -> 0 there (with PlusConfig.evade_horizon 4 s and a 2 s moving horizon).
  # 1 s (the paper hybrid's, variant safety_1s) lets blind crowds corner it.
  safety_horizon: 8.0

# The paper's claims, each as a checkable statement over a results folder (grammar:
# pathbench.studies.claims). `pathbench report` evaluates them on the folder it reports: the
# grid claims (gains swept) on results/paper, the fair comparison on results/compare;
# a claim whose runs a folder lacks is "not testable here".
# Speeds, as the paper uses them: low 10 km/h, medium 15-30 km/h, high 35-50 km/h.
claims:
  - id: mpc_best_medium_speed
    quote: "MPC performs better than the other trackers at medium speed"
    where: {scenario: tracking, speed_kmh: [15, 20, 30],
            tracker: [pure_pursuit, stanley, pid, lqr, mpc]}     # the paper's field
    best_in: {tracker: mpc, metric: rms_cte, per: [course, speed_kmh]}
    reason: >-
      pathbench's MPC predicts with the paper's kinematic bicycle, while LQR uses the
      dynamic error model with an understeer feed-forward; on curves the kinematic
      prediction leaves a steady-state error that LQR does not have (on the 20 m circle at
      35 km/h, and removed by the dynamic model: tests/test_mpc.py; the next claim is the
      same statement with equal model information).
  - id: mpc_best_medium_speed_equal_model
    quote: "MPC performs better than the other trackers at medium speed"
    caveat: >-
      tested on MPC with the dynamic prediction model (mpc_dynamic: the model information
      LQR has) instead of the paper's kinematic one; the kinematic MPC is left out of the
      field so that the two MPCs do not split the cells between them.
    where: {scenario: tracking, speed_kmh: [15, 20, 30],
            tracker: [pure_pursuit, stanley, pid, lqr, mpc_dynamic, rear_wheel_feedback]}
    best_in: {tracker: mpc_dynamic, metric: rms_cte, per: [course, speed_kmh]}
    reason: >-
      where it is not best it ties with LQR, which has the same model: on a circle at
      constant curvature there is nothing ahead for MPC's preview to see.
  - id: mpc_preview_changing_curvature
    quote: "MPC's preview of the path is what helps where the curvature changes"
    caveat: >-
      tested with equal model information: MPC on the dynamic model (mpc_dynamic) against
      LQR, which has the same model but previews the curvature only by the steering lag,
      on the courses whose curvature changes (lane changes, sinusoids, figure-eight, U-turn).
    where: {scenario: tracking, course: [lane_change, sinusoid, figure_eight, u_turn,
                                         lane_change_80m, sinusoid_100m]}
    better_than: {tracker: mpc_dynamic, than: [lqr], metric: rms_cte, per: [course, speed_kmh]}
  - id: mpc_robust
    quote: "MPC is robust: its performance varies little across paths and speeds"
    where: {scenario: tracking}
    less_change_than: {tracker: mpc, than: [pure_pursuit, stanley, pid, lqr], metric: rms_cte,
                       across: [course, speed_kmh], floor: 0.001}
    reason: >-
      across paths and speeds MPC's error varies more than LQR's: on the curves at 35 km/h the
      kinematic prediction's steady-state error grows with the lateral acceleration, which the
      dynamic model behind LQR accounts for.
  - id: mpc_most_expensive
    quote: "MPC is the most expensive to compute (its only demerit)"
    where: {scenario: tracking, tracker: [pure_pursuit, stanley, pid, lqr, mpc]}
    best_in: {tracker: mpc, metric: ctrl_ms_mean, order: highest, per: [course, speed_kmh]}
  - id: pp_straight_offset
    quote: "Pure pursuit, straight: a steady-state error of about 0.1 m whatever k"
    where: {tracker: pure_pursuit, course: straight, scenario: recovery}
    within_range: {metric: ss_cte, abs: true, range: [0.05, 0.15]}
    reason: >-
      a pure-pursuit law on a straight line has its only equilibrium on the line (the
      look-ahead chord is along the line only when the rear axle is on it), and pathbench's
      car converges to it; the paper's 0.1 m floor does not follow from the law.
  - id: pp_circle_low_speed_similar
    quote: "Pure pursuit, circle: results similar for all k at low speed"
    where: {tracker: pure_pursuit, course: circle, speed_kmh: 10, scenario: tracking}
    similar_across: {metric: ss_cte, abs: true, along: tracker.k, factor: 1.5}
  - id: pp_circle_high_speed_k
    quote: "Pure pursuit, circle: at high speed a larger k gives a much larger steady-state error"
    where: {tracker: pure_pursuit, course: circle, speed_kmh: 35, scenario: tracking}
    monotonic_in: {metric: ss_cte, abs: true, along: tracker.k, direction: increasing}
  - id: pp_circle_high_speed_size
    quote: "Pure pursuit, circle, high speed: steady-state errors of ~0.2 m to ~0.5 m"
    where: {tracker: pure_pursuit, course: circle, speed_kmh: 35, scenario: tracking}
    within_range: {metric: ss_cte, abs: true, range: [0.15, 0.6]}
    reason: >-
      no established reason: the paper gives no vehicle parameters, and pathbench's e2o
      (tyres, inertia, steering lag and delay) is estimated (docs/models.md, Vehicles), so
      magnitudes that depend on them may differ; the claim is kept as the paper states it.
  - id: pp_sinusoid_peak
    quote: "Pure pursuit, sinusoid, high speed: the error peaks near 0.5 m at the extrema"
    where: {tracker: pure_pursuit, course: sinusoid, speed_kmh: 35, scenario: tracking}
    within_range: {metric: max_abs_cte, range: [0.3, 0.7]}
    reason: >-
      no established reason: the paper gives no vehicle parameters, and pathbench's e2o
      (tyres, inertia, steering lag and delay) is estimated (docs/models.md, Vehicles), so
      magnitudes that depend on them may differ; the claim is kept as the paper states it.
  - id: pp_lane_change_peaks
    quote: "Pure pursuit, lane change, high speed: oscillatory, with peaks up to 0.5 m"
    where: {tracker: pure_pursuit, course: lane_change, speed_kmh: 35, scenario: tracking}
    within_range: {metric: max_abs_cte, range: [0.3, 0.7]}
    reason: >-
      no established reason: the paper gives no vehicle parameters, and pathbench's e2o
      (tyres, inertia, steering lag and delay) is estimated (docs/models.md, Vehicles), so
      magnitudes that depend on them may differ; the claim is kept as the paper states it.
  - id: pp_lane_change_k_damps
    quote: "Pure pursuit, lane change: a larger k damps the oscillation"
    where: {tracker: pure_pursuit, course: lane_change, speed_kmh: 35, scenario: tracking}
    monotonic_in: {metric: steer_reversal_rate, along: tracker.k, direction: decreasing}
  - id: stanley_circle_offset
    quote: "Stanley, circle: a steady-state error of 0.3-0.4 m"
    where: {tracker: stanley, course: circle, scenario: tracking}
    within_range: {metric: ss_cte, abs: true, range: [0.3, 0.4]}
    reason: >-
      no established reason: the paper gives no vehicle parameters, and pathbench's e2o
      (tyres, inertia, steering lag and delay) is estimated (docs/models.md, Vehicles), so
      magnitudes that depend on them may differ; the claim is kept as the paper states it.
  - id: stanley_circle_low_k_oscillates
    quote: "Stanley, circle: lowering k cannot remove that error without oscillation"
    where: {tracker: stanley, course: circle, scenario: tracking}
    monotonic_in: {metric: steer_reversal_rate, along: tracker.k, direction: decreasing,
                   per: [speed_kmh]}
  - id: stanley_straight_zero
    quote: "Stanley, straight: about zero error"
    where: {tracker: stanley, course: straight}
    within_range: {metric: ss_cte, abs: true, range: [0.0, 0.02]}
  - id: stanley_sinusoid_below
    quote: "Stanley, sinusoid: below 0.5 m"
    where: {tracker: stanley, course: sinusoid, scenario: tracking}
    within_range: {metric: max_abs_cte, range: [0.0, 0.5]}
  - id: stanley_beats_pp_pid_high_speed
    quote: "Stanley is better than pure pursuit and PID at higher speeds"
    where: {scenario: tracking, speed_kmh: [35, 50]}
    better_than: {tracker: stanley, than: [pure_pursuit, pid], metric: rms_cte,
                  per: [course, speed_kmh]}
    reason: >-
      Stanley's law has no curvature feed-forward: on sustained curvature (the arcs) its
      steady-state error grows with speed, while pure pursuit's look-ahead chord on an arc
      commands the arc's curvature by construction.
  - id: pid_most_sensitive
    quote: "PID steering is the most sensitive to its gains"
    where: {scenario: tracking}
    more_sensitive_than: {tracker: pid, than: [pure_pursuit, stanley, lqr, mpc],
                          metric: rms_cte, per: [course, speed_kmh]}
    reason: >-
      a sensitivity measured over a hand-picked grid is set by the grid's span: the paper
      campaign's MPC weights span 100x (w_cte 1-100), PID's kp 4x (0.05-0.2).
  - id: pid_lane_change_fails
    quote: "PID, lane change at high speed: fails to converge for every gain tried"
    where: {tracker: pid, course: lane_change, speed_kmh: 35, scenario: recovery}
    fails_in: {condition: not_settled}
    reason: >-
      no established reason: the paper gives no vehicle parameters, and pathbench's e2o
      (tyres, inertia, steering lag and delay) is estimated (docs/models.md, Vehicles), so
      magnitudes that depend on them may differ; the claim is kept as the paper states it.
  - id: pid_circle_low_kp
    quote: "PID, circle: a low Kp makes the error blow up at all speeds"
    where: {tracker: pid, course: circle, tracker.kp: 0.05}
    fails_in: {condition: {metric: max_abs_cte, above: 1.0}}
  - id: lqr_constant_curvature
    quote: "LQR handles constant-curvature paths at all speeds"
    where: {tracker: lqr, course: circle, scenario: tracking}
    within_range: {metric: ss_cte, abs: true, range: [0.0, 0.05]}
    reason: >-
      no established reason: the paper gives no vehicle parameters, and pathbench's e2o
      (tyres, inertia, steering lag and delay) is estimated (docs/models.md, Vehicles), so
      magnitudes that depend on them may differ; the claim is kept as the paper states it.
  - id: lqr_changing_curvature
    quote: "LQR struggles where curvature changes quickly at higher speed"
    where: {tracker: lqr, course: [lane_change, sinusoid], scenario: tracking}
    monotonic_in: {metric: rms_cte, along: speed_kmh, direction: increasing, per: [course]}
    reason: >-
      pathbench's LQR takes its curvature feed-forward ahead by the steering lag plus delay
      (preview_s), which anticipates quick changes of curvature.
  - id: lqr_haywire
    quote: "LQR can go haywire (diverge) if not limited (pathbench's actuators are always limited)"
    where: {tracker: lqr}
    fails_in: {condition: diverged, quantifier: any}
  - id: geometric_adequate
    quote: "Geometric methods (pure pursuit, Stanley) are adequate up to medium speed on simple paths"
    where: {tracker: [pure_pursuit, stanley], speed_kmh: [10, 15, 20], scenario: tracking,
            estimator: truth}
    within_range: {metric: max_abs_cte, range: [0.0, 0.5]}
  - id: adaptive_pid_mass
    quote: "Adaptive PID keeps its settling time under +180 kg better than PID"
    where: &mass_only {plant.drive_force_scale: 1.0, plant.rolling_resistance_scale: 1.0,
                       road.grade_pct: 0}
    less_change_than: {by: speed_controller, tracker: adaptive_pid, than: [pid],
                       metric: settling_time, across: [plant.mass_delta_kg]}
    caveat: >-
      against a PID at the adaptive controller's initial gains, which is slower nominally
      (the longitudinal report's step-response table): not a matched comparison; the
      adaptive controller's gains reach their bound within a fraction of a second of the
      step (the adaptive gains figure).
  - id: adaptive_pid_mass_vs_bounded_gains
    quote: "Adaptive PID keeps its settling time under +180 kg better than PID"
    where: *mass_only
    caveat: >-
      tested against a fixed PID at the bounded adaptive controller's gain bounds
      (pid_at_bound: 3 x the initial gains), instead of a PID at the initial gains.
    less_change_than: {by: speed_controller, tracker: adaptive_pid, than: [pid_at_bound],
                       metric: settling_time, across: [plant.mass_delta_kg]}
    reason: >-
      with the bound active the adaptive controller is a fixed PID at the bounded gains: the
      two give the same responses, nominal and with +180 kg.
  - id: adaptive_pid_mass_matched
    quote: "Adaptive PID keeps its settling time under +180 kg better than PID"
    where: *mass_only
    caveat: >-
      tested against the matched baseline: a PID tuned by pathbench match to the bounded
      adaptive controller's nominal step response (pid_matched, from
      campaigns/fragments/longitudinal_matched.yaml; the same settling and rise time on the nominal
      car within 5 %, tested).
    less_change_than: {by: speed_controller, tracker: adaptive_pid, than: [pid_matched],
                       metric: settling_time, across: [plant.mass_delta_kg]}
    reason: >-
      at equal nominal performance the fixed PID changes as little: the bounded adaptive
      controller's gains sit at their bound through the transient, so it is a fixed PID
      with those gains, and the matched PID's gains are close to them.
  - id: adaptive_pid_mass_matched_rise
    quote: "Adaptive PID keeps its rise time under +180 kg better than PID"
    where: *mass_only
    caveat: against the matched baseline (pid_matched), as the claim above.
    less_change_than: {by: speed_controller, tracker: adaptive_pid, than: [pid_matched],
                       metric: rise_time, across: [plant.mass_delta_kg]}
    reason: >-
      the rise from standstill is at full throttle for both: it is set by the drive force
      and the mass, not by the controller.
  - id: adaptive_pid_paper_rule_mass
    quote: "Adaptive PID keeps its settling time under +180 kg better than PID"
    where: *mass_only
    caveat: >-
      the paper's own rule (adaptive_pid_paper: no gain bound, no leak; its gains wind up:
      the report's adaptive gains table) against a PID tuned by pathbench match to its own
      nominal step response (pid_matched_paper; its kp ends at the top of its search range,
      pathbench match says so, and its nominal settling time is within 5 % of the rule's).
    less_change_than: {by: speed_controller, tracker: adaptive_pid_paper,
                       than: [pid_matched_paper], metric: settling_time,
                       across: [plant.mass_delta_kg]}
    reason: >-
      matching the paper's rule takes high fixed gains (the matched kp ends at the top of
      its search range), and high gains are what keeps the settling time under the added
      mass; the rule itself only gets there by winding its gains up during the transient,
      where they stay without a leak (the adaptive gains figure).
  - id: loop_closure_drift
    quote: "Dead reckoning drifts about 1.2 m over the 235 m loop"
    where: {course: loop, estimator: ekf}
    within_range: {metric: final_loc_error, range: [1.0, 1.4]}
  - id: square_vs_sine_identification
    quote: "Gains identified from a square wave and from a sine differ; the sine's make the throttle fluctuate"
    where: {scenario: tracking}
    better_than: {by: speed_controller, tracker: pid_square, than: [pid_sine],
                  metric: throttle_activity, per: [estimator]}
    caveat: >-
      tested on the designs of pathbench identify --input square,sine (results/identify):
      each record's gains, run from standstill to 20 km/h with perfect sensing and with the
      wheel encoder and EKF; the claim holds if the square-wave design's throttle activity
      is lower than the sine's beyond the tie margin.
    reason: >-
      both records pin the same quantity, the initial slope K/τ of the throttle → speed
      response (the identification table: τ itself is not identifiable from either 60 s
      record), and the PI design for a 4 s rise depends on little else, so the two designs
      nearly coincide; the paper's sine record may have seen a different part of its car's
      response (its period and amplitude are not given).

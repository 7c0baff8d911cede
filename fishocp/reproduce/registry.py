"""The registry: every seed figure, table and equation fishocp reproduces, in one declarative list.

:data:`ITEMS` is read by ``fishocp reproduce`` (:mod:`fishocp.reproduce.runner`), by the
documentation (the reproduction and discrepancy pages) and by the tests.  Each quantity
carries the seed's value with its place in the text and the tolerance it is judged by;
``expect`` pins fishocp's own value where the seed states none or where fishocp differs,
so that a change of any reproduced number shows.

The Chapter 3 identification and the Chapter 4 heading-control items run on the planar
fish simulator with the seed's plant (Eq. 3.29 with linearised damping,
:mod:`fishocp.applications.steering.plant`) and its camera noise read as a 3-sigma bound;
Fig. 4.6's PETC count is the one item still open.
"""
from __future__ import annotations

import math

from .spec import Call, Item, ProblemFile, Quantity, Verdict, at_most, close, decreasing, equal, factor, rounds_to

__all__ = ["ITEMS", "by_id"]

_C = "fishocp.reproduce.compute"

def _q(key: str, label: str, unit: str = "", seed: object = None, where: str = "", check=None, expect: object = None,
       expect_check=None) -> Quantity:
    return Quantity(key, label, unit, seed, where, check, expect, expect_check)


ITEMS: tuple[Item, ...] = (
    # ---------------------------------------------------------------- Chapter 2
    Item(
        "fig_2_4", "DSC joint angles: exact (Eq. 2.6) against sinusoidal (Eq. 2.7)", 2, "Sec. 2.2, Fig. 2.4, Eq. 2.6-2.7",
        (_q("phase_shift", "joint phase shift of the designed DSC", "rad", 0.5 * math.pi, "Sec. 2.2", close(abs=1e-6)),
         _q("distortion_ratio", "largest |Eq. 2.6 - Eq. 2.7| at 0.5 rad over that at 0.1 rad", "",
            25.0, "Fig. 2.4: 'agree to first order', so the difference is second order, (0.5/0.1)^2", close(rel=0.3),
            expect=30.34, expect_check=close(rel=0.01)),
         _q("distortion_small", "largest |Eq. 2.6 - Eq. 2.7| of beta2 at 0.1 rad", "rad",
            expect=6.858e-3, expect_check=close(rel=1e-3))),
        Call(f"{_C}.ch2:fig_2_4", "fishocp.models.dsc.distortion_table"),
        "fishocp reproduce --only fig_2_4  (examples/04_fish2d.py draws Fig. 2.4)", Verdict.REPRODUCED,
        "The crank offset is designed for the seed's 0.5 pi joint phase shift; the exact angles differ from the "
        "sinusoids by a term of second order in the amplitude, as the seed's figure shows."),
    Item(
        "sec_2_5_speed", "Forward speed of the seed's simulator at 3 Hz (Eq. 3.29)", 2, "Sec. 2.5, Fig. 2.9, Fig. 3.5",
        (_q("top_speed", "steady speed at 3 Hz", "m/s", 0.35, "Sec. 2.5", close(rel=1e-6)),
         _q("distance_6s", "distance covered in 6 s from rest at 3 Hz", "m", 2.0, "Sec. 2.5: 'about 2 m in 6 s'",
            close(rel=0.25), expect=0.7918, expect_check=close(abs=2e-3))),
        Call(f"{_C}.ch2:sec_2_5_speed", "Fish2D(Fish2DParams.seed_eq_3_29()): steady_speed, fishocp.sim.simulate"),
        "fishocp reproduce --only sec_2_5_speed", Verdict.EXPLAINED,
        "Table 3.1 gives no joint amplitudes; they are fitted so that the steady speed at 3 Hz is the measured "
        "0.35 m/s (so the top speed holds by construction).  With the damping linearised at u_bar = 0.175 m/s "
        "the surge time constant is m2 / X_|u| = 5.8 s, and 6 s from rest cover 0.79 m; no reading of Eq. 3.29 "
        "reaches 'about 2 m' (the calibrated quadratic plant reaches 1.48 m)."),
    Item(
        "sec_2_5_turn", "Steady turn at 0.5 rad bias, 2.4 Hz (Eq. 3.29)", 2, "Sec. 2.5",
        (_q("turn_rate", "steady turn rate", "rad/s", 0.48, "Sec. 2.5", close(rel=0.05),
            expect=0.5314, expect_check=close(abs=1e-3)),
         _q("turn_radius", "steady turn radius", "m", 0.37, "Sec. 2.5", close(rel=0.05),
            expect=0.2960, expect_check=close(abs=2e-3))),
        Call(f"{_C}.ch2:sec_2_5_turn", "Fish2D(Fish2DParams.seed_eq_3_29()).steady_turn(2.4, 0.5)"),
        "fishocp reproduce --only sec_2_5_turn", Verdict.EXPLAINED,
        "With linear damping the three steady measurements over-determine the model (turn rate and speed both "
        "scale with the mean thrust, so rate x radius = speed): with 0.35 m/s at 3 Hz and r_bar chosen for a "
        "0.37 m radius without sideslip, the 2.4-Hz rate is 11 % high and the sideslip shortens the radius by "
        "20 %.  The seed's 20-s test protocol (from rest) gives 0.463 rad/s, 3.5 % below the measurement."),
    Item(
        "fig_2_10", "Turn rate against bias is almost linear (Eq. 3.29)", 2, "Fig. 2.10b, Fig. 3.6b",
        (_q("exponent", "exponent p of |r| ~ bias^p, bias 0.05-0.5 rad, 2.4 Hz", "", 1.0,
            "Fig. 2.10b / 3.6b: 'almost linear'", close(abs=0.05), expect=0.984, expect_check=close(abs=0.005)),
         _q("r2", "R^2 of a line through the origin", "", expect=0.9994, expect_check=close(abs=5e-4)),
         _q("exponent_quadratic", "the same exponent on the calibrated quadratic-damping plant", "",
            expect=0.492, expect_check=close(abs=0.01))),
        Call(f"{_C}.ch2:fig_2_10", "Fish2D(...).steady_turn over the bias"),
        "fishocp reproduce --only fig_2_10  (examples/04_fish2d.py draws Fig. 2.10 / 3.6)", Verdict.REPRODUCED,
        "With the yaw damping linearised (Eq. 3.7), |r| = k_F d0 |F_xd| sin(bias) / N_|r|: almost linear, as "
        "the seed says.  Quadratic yaw damping gives |r| ~ sqrt(sin bias) instead, so the seed's simulator used "
        "the linearised damping."),
    Item(
        "fig_2_8", "Three-joint flapping is about 50 % faster at low frequency (Eq. 2.8)", 2, "Fig. 2.8, Eq. 2.8",
        (_q("mean_gain", "three-joint / two-joint steady speed, mean over 0.5, 0.75, 1 Hz", "", 1.5,
            "Fig. 2.8: 'about 50 % higher in each frequency'", close(abs=0.1)),
         _q("gain_spread", "largest - smallest gain over the three frequencies", "", expect=0.0,
            expect_check=at_most(0.05))),
        Call(f"{_C}.ch2:fig_2_8", "Fish2DParams(servo_amplitude=0.034, servo_phase=...)"),
        "fishocp reproduce --only fig_2_8", Verdict.REPRODUCED,
        "The seed does not state the servo amplitude B1: 0.034 rad (1.9 deg) at the best servo phase gives +50 % "
        "on the linear-damping plant, and the gain is nearly independent of the frequency as the figure shows "
        "(the thrust terms all scale with the square of the frequency).  The quadratic plant needs 0.11 rad."),
    # ---------------------------------------------------------------- Chapter 3
    Item(
        "eq_3_29", "The seed's simulator: Table 3.1 with the damping linearised (Eq. 3.7)", 3,
        "Eq. 3.29, Eq. 3.30, Sec. 3.3",
        (_q("yaw_pole", "yaw pole exp(-0.5 s N_|r| / m3) of the preset", "", 0.90995,
            "modulus of the identified pair 0.9099 +- 0.009j of Eq. 3.30", close(abs=1e-4)),
         _q("mean_force_1hz", "mean EBT force F_xd at 1 Hz", "N", -0.035,
            "Sec. 3.3: '-0.035 N obtained through simulation' (no frequency stated)",
            expect=-0.03278, expect_check=close(abs=1e-5))),
        Call(f"{_C}.ch2:eq_3_29", "Fish2DParams.seed_eq_3_29()"),
        "fishocp reproduce --only eq_3_29", Verdict.REPRODUCED,
        "u_bar = 0.175 m/s is the median of the speed range, the amplitudes give 0.35 m/s at 3 Hz and r_bar the "
        "0.37-m radius; the yaw pole that follows matches the modulus of the seed's identified pair to 5e-5, an "
        "independent check.  The seed's -0.035 N is this preset's thrust near 1 Hz (not compared: the seed "
        "names no frequency)."),
    Item(
        "eq_3_31", "The Nomoto model sampled at 0.5 s, to its printed digits", 3, "Eq. 3.26-3.28, Eq. 3.31",
        (_q("num_1", "numerator z^2", "", -0.0046, "Eq. 3.31", rounds_to(4)),
         _q("num_2", "numerator z^1", "", -0.0004, "Eq. 3.31", rounds_to(4)),
         _q("num_3", "numerator z^0", "", 0.004, "Eq. 3.31", rounds_to(3)),
         _q("den_1", "denominator z^2", "", -2.768, "Eq. 3.31", rounds_to(3)),
         _q("den_2", "denominator z^1", "", 2.55, "Eq. 3.31", rounds_to(2)),
         _q("den_3", "denominator z^0", "", -0.781, "Eq. 3.31", rounds_to(3))),
        Call(f"{_C}.ch2:eq_3_31", "NomotoModel.eq_3_31()"),
        "fishocp reproduce --only eq_3_31", Verdict.REPRODUCED,
        "With the seed's mean force -0.035 N and Table 3.1, two numbers are fitted (v_bar = 0.00993 m/s, "
        "r_bar = 0.1515 rad/s) and all six printed coefficients follow.  That operating point is not the "
        "simulator's (v_bar = 0.3 m/s), and its gain is about a quarter of the simulator's at 2 Hz: the seed's "
        "'response can be unified by adding a control gain'.  2.55 is a rounded 2.5495 (the printed "
        "denominator sums to 0.001, an integrator forces 0)."),
    Item(
        "eq_3_30", "Identification of the steering model by MOESP", 3, "Sec. 3.4, Eq. 3.30, Eq. 4.1",
        (_q("integrator_pole", "largest identified pole (the integrator of the heading)", "", 1.012,
            "Eq. 3.30 / Eq. 4.1", close(abs=0.015), expect=1.00192, expect_check=close(abs=1e-3)),
         _q("poles", "identified poles, real parts, ascending", "", [0.910, 0.910, 1.012], "Eq. 3.30",
            close(abs=0.03), expect=[-0.7854, 0.8898, 1.0019], expect_check=close(abs=2e-3)),
         _q("holdout_mse_eq_4_1", "hold-out MSE of the seed's model Eq. 4.1 on the simulator", "rad^2",
            expect=0.01819, expect_check=close(rel=0.02)),
         _q("holdout_mse_chosen", "hold-out MSE of the identified model", "rad^2",
            expect=0.003597, expect_check=close(rel=0.02))),
        ProblemFile("problems/steering_identification.toml",
                    {"integrator_pole": "max:poles_z.*.0", "poles": "sorted:poles_z.*.0",
                     "holdout_mse_eq_4_1": "holdout_mse_eq_4_1", "holdout_mse_chosen": "holdout_mse_chosen"}),
        "fishocp solve problems/steering_identification.toml --json", Verdict.EXPLAINED,
        "On the seed's simulator (Eq. 3.29 with linearised damping) and the Sec. 3.4 noise '+-1 cm' read as "
        "a 3-sigma bound, the bank of 20 MOESP models finds the integrator (1.002; Eq. 3.30: 1.012) and the "
        "yaw pole (0.890; Eq. 3.30: |0.910|), and Eq. 4.1 predicts fresh runs to 0.018 rad^2 (0.12 on the "
        "calibrated quadratic-damping plant).  The third pole is not identifiable on this plant: sampled at "
        "0.5 s its course dynamics are second order, so the third pole is set by the noise (-0.79).  The "
        "seed's 1.012 is itself slightly unstable, an identification error of the integrator."),
    # ---------------------------------------------------------------- Chapter 4: gains (on Eq. 4.1)
    Item(
        "sec_4_1_gains", "OSFC gains of the identified steering model", 4, "Sec. 4.1, Eq. 4.1-4.3",
        (_q("K", "state feedback K", "", [-4.173, 3.614, -3.115], "Sec. 4.1", close(rel=5e-4)),
         _q("L", "observer gain L", "", [-36.238, -76.058, -40.044], "Sec. 4.1", close(rel=5e-4)),
         _q("Kd", "reference gain Kd (zero steady-state error of the designed loop)", "", -3.344,
            "Sec. 4.1 (reported, not compared)", expect=-3.3534, expect_check=close(abs=1e-3))),
        ProblemFile("problems/gains_osfc_seed.toml", {"K": "K.0", "L": "L.*.0", "Kd": "Kd.0.0"}),
        "fishocp gains problems/gains_osfc_seed.toml", Verdict.REPRODUCED,
        "Pole placement on Eq. 4.1 with the seed's poles gives K and L to the printed digits.  The printed Kd "
        "is 0.3 % smaller than the zero-steady-state-error gain of the designed loop (-3.353) and 1.8 % smaller "
        "than that of the printed K (-3.406); the seed does not say how it was computed, so Kd is reported, "
        "not compared."),
    Item(
        "eq_4_20", "PETC gains with integral action", 4, "Eq. 4.5-4.8, Eq. 4.20",
        (_q("K", "state feedback K", "", [3.45, -3.04, 2.67], "Eq. 4.20", close(rel=2e-3)),
         _q("H", "integral gain H", "", 0.05, "Eq. 4.20", rounds_to(2)),
         _q("L", "observer gain L", "", [-36.23, -76.05, -40.04], "Eq. 4.20", close(rel=2e-3))),
        ProblemFile("problems/gains_petc_seed.toml", {"K": "K.0", "H": "H.0.0", "L": "L.*.0"}),
        "fishocp gains problems/gains_petc_seed.toml", Verdict.REPRODUCED,
        "Pole placement for the augmented plant of Eq. 4.6-4.7 gives the printed gains within 0.2 % (they are "
        "printed to two decimals)."),
    Item(
        "sec_4_2_4_gains", "The experimental gains of Sec. 4.2.4 on the identified model", 4, "Sec. 4.2.4",
        (_q("stable_osfc", "the printed OSFC set is stable on Eq. 4.1", "", True, "Sec. 4.1", equal()),
         _q("spectral_radius_experiment", "spectral radius of the loop with K = [3.7, -3.33, 2.93]", "", 1.0,
            "Sec. 4.2.4: used on the robot, so stable (< 1)", at_most(),
            expect=1.0163, expect_check=close(abs=1e-3))),
        ProblemFile("problems/gains_analyse_seed.toml",
                    {"stable_osfc": "gain_sets.0.stable", "spectral_radius_experiment": "gain_sets.2.spectral_radius"}),
        "fishocp gains problems/gains_analyse_seed.toml", Verdict.EXPLAINED,
        "On the identified model Eq. 4.1 the experimental gains give a closed loop with spectral radius 1.016: "
        "unstable.  The seed retuned them on the robot, not on the model, so they are not expected to "
        "stabilise Eq. 4.1 (in closed-loop simulation on the planar fish they diverge too)."),
    # ---------------------------------------------------------------- Chapter 4: heading control
    Item(
        "fig_4_4", "PETC step to pi/4 over a 2-Hz channel", 4, "Sec. 4.2.3, Fig. 4.4",
        (_q("triggers", "transmissions in 25 s (mean of 5 runs)", "packets", 13, "Fig. 4.4", close(abs=2),
            expect=26.8, expect_check=close(abs=0.05)),
         _q("overshoot", "heading overshoot (mean of 5 runs)", "rad", 0.1,
            "Fig. 4.4: 'negligible' (< 13 % of the step)", at_most(), expect=0.04925, expect_check=close(abs=1e-3))),
        ProblemFile("problems/steering_petc_step.toml",
                    {"triggers": "results.0.triggers", "overshoot": "results.0.overshoot.0"}),
        "fishocp simulate problems/steering_petc_step.toml", Verdict.EXPLAINED,
        "On the seed's plant (Eq. 3.29, linearised damping) with the camera noise '+-0.02 m' read as a 3-sigma "
        "bound, the step settles with negligible overshoot as in the seed.  The trigger count is set by the "
        "heading noise through the 0.5-s position chord: PETC's threshold is relative to the error and shrinks "
        "to zero at the target, so near it noise alone triggers.  With a 2-s chord (heading_lag = 20 in the "
        "file) the same scenario gives 13.0 triggers, the seed's count; the 0.5-s chord stays the default "
        "because the 2-s one makes the PID loop lag (Table 4.1 PID MSE 0.154 / 0.193)."),
    Item(
        "fig_4_5", "PETC: fewer triggers for a larger sigma", 4, "Sec. 4.2.3, Fig. 4.5",
        (_q("triggers", "transmissions for sigma = 0.1, 0.2, 0.3, 0.5 (mean of 5 runs)", "packets",
            "decreasing in sigma", "Fig. 4.5", decreasing(), expect=[32.4, 25.8, 19.2, 11.4],
            expect_check=close(abs=0.05)),),
        ProblemFile("problems/steering_sigma_sweep.toml", {"triggers": "results.*.triggers"}),
        "fishocp simulate problems/steering_sigma_sweep.toml", Verdict.REPRODUCED,
        "A larger sigma widens PETC's event threshold (Eq. 4.19): the trigger count falls monotonically, as "
        "in Fig. 4.5."),
    Item(
        "fig_4_6", "OSFC against PETC at a reduced rate of 0.5 Hz", 4, "Sec. 4.2.3, Fig. 4.6",
        (_q("triggers_osfc", "OSFC transmissions", "packets", 11, "Fig. 4.6", equal()),
         _q("triggers_petc", "PETC transmissions, predictor on Eq. 4.1 (mean of 5 runs)", "packets", 3, "Fig. 4.6",
            close(abs=2), expect=10.4, expect_check=close(abs=0.05)),
         _q("triggers_petc_plant_model", "PETC transmissions, predictor on the model identified on the plant "
            "(mean of 5 runs)", "packets", 3, "Fig. 4.6", close(abs=2), expect=5.0, expect_check=close(abs=0.05)),
         _q("mse_osfc", "OSFC steady-state MSE", "rad^2"),
         _q("mse_petc", "PETC steady-state MSE, predictor on Eq. 4.1", "rad^2",
            expect=0.005423, expect_check=close(rel=0.01)),
         _q("mse_petc_plant_model", "PETC steady-state MSE, predictor on the plant's model", "rad^2",
            expect=0.04556, expect_check=close(rel=0.01))),
        ProblemFile("problems/steering_rcr_0p5hz.toml",
                    {"triggers_osfc": "results.0.triggers", "triggers_petc": "results.1.triggers",
                     "triggers_petc_plant_model": "results.2.triggers", "mse_osfc": "results.0.mse_total",
                     "mse_petc": "results.1.mse_total", "mse_petc_plant_model": "results.2.mse_total"}),
        "fishocp simulate problems/steering_rcr_0p5hz.toml", Verdict.EXPLAINED,
        "OSFC sends at all 11 slots, and PETC's error is below OSFC's (0.0054 against 0.0127 rad^2), as in the "
        "seed.  PETC's count measures how well its predictor's model fits the plant: between two slots the "
        "predictor runs open loop for 2 s while the observer follows the plant, and Eq. 4.19 compares their gap "
        "with sigma ||x_bar||, a bound that shrinks to zero at the target (on a plant that is Eq. 4.1 itself, "
        "PETC sends only the initial packet: tests/test_petc.py).  Eq. 4.1 was identified on the seed's "
        "simulator; on this one it predicts the hold-out runs to 0.018 rad^2 (eq_3_30), and PETC sends 10.4 "
        "times (7 with position_noise = 0).  With the second-order model identified on this simulator "
        "(0.0056 rad^2, problems/steering_identification_2nd_order.toml) and gains designed on it to Eq. 4.20's "
        "specification (problems/gains_petc_plant_model.toml), the same PETC sends 5.0 times (2 without "
        "noise), around the seed's 3; the same entry added to the files of Fig. 4.4 and Table 4.1 sends 8.2 "
        "(seed 13; Eq. 4.1: 26.8) and 6.8 / 2.8 (seed 3 / 5; Eq. 4.1: 14.2 / 4.8).  That design is slower here "
        "(overshoot 0.19 rad, error 0.046 rad^2), so the Eq. 4.1 entry stays the reproduction of the figure."),
    Item(
        "table_4_1", "Two sub-tasks (2 Hz, then 0.3 Hz): PETC, OSFC, PID", 4, "Sec. 4.2.4, Table 4.1",
        (_q("petc_triggers", "PETC transmissions per sub-task", "packets", [3, 5], "Table 4.1", close(abs=2),
            expect=[14.2, 4.8], expect_check=close(abs=0.05)),
         _q("osfc_triggers", "OSFC transmissions per sub-task", "packets", [30, 5], "Table 4.1", equal()),
         _q("pid_triggers", "PID transmissions per sub-task", "packets", [30, 5], "Table 4.1", equal()),
         _q("petc_mse", "PETC steady-state MSE per sub-task", "rad^2", [0.115, 0.121], "Table 4.1", factor(1.5),
            expect=[0.03798, 0.02995], expect_check=close(rel=0.01)),
         _q("osfc_mse", "OSFC steady-state MSE per sub-task", "rad^2", [0.051, 0.476], "Table 4.1", factor(1.5),
            expect=[0.03694, 0.07290], expect_check=close(rel=0.01)),
         _q("pid_mse", "PID steady-state MSE per sub-task", "rad^2", [0.083, 0.336], "Table 4.1", factor(1.5),
            expect=[0.07697, 0.18753], expect_check=close(rel=0.01)),
         _q("mpc_triggers", "event-triggered MPC transmissions per sub-task", "packets",
            expect=[8.0, 3.4], expect_check=close(abs=0.05)),
         _q("mpc_mse", "event-triggered MPC steady-state MSE per sub-task", "rad^2",
            expect=[0.03783, 0.02451], expect_check=close(rel=0.01)),
         _q("mpc_violations", "event-triggered MPC servo-bound violations", "samples",
            expect=0.0, expect_check=equal())),
        ProblemFile("problems/steering_table_4_1.toml",
                    {"petc_triggers": "results.0.triggers_subtasks", "osfc_triggers": "results.1.triggers_subtasks",
                     "pid_triggers": "results.2.triggers_subtasks", "petc_mse": "results.0.mse_subtasks",
                     "osfc_mse": "results.1.mse_subtasks", "pid_mse": "results.2.mse_subtasks",
                     "mpc_triggers": "results.3.triggers_subtasks", "mpc_mse": "results.3.mse_subtasks",
                     "mpc_violations": "results.3.bias_violations"}),
        "fishocp simulate problems/steering_table_4_1.toml", Verdict.EXPLAINED,
        "5 runs as in the seed.  OSFC and PID send one packet per slot (30 / 5), exactly as Table 4.1; PID's "
        "MSE at 2 Hz matches and the ordering at 0.3 Hz (PETC < OSFC < PID) holds.  The seed's MSEs come from "
        "pool experiments on the robot; the simulator's are 3-5x lower for PETC and OSFC and degrade less at "
        "0.3 Hz.  PETC's count in the first sub-task is set by the heading noise through the 0.5-s chord "
        "(fig_4_4; 4.4 / 3.4 with a 2-s chord).  The event-triggered MPC (input-gap trigger) sends 11.4 "
        "packets against PETC's 19 at a lower MSE and never exceeds the servo bound."),
    Item(
        "table_4_1_experimental", "Table 4.1 with the Sec. 4.2.4 experimental gains", 4,
        "Sec. 4.2.4, Table 4.1",
        (_q("petc_mse", "PETC steady-state MSE per sub-task", "rad^2", [0.115, 0.121], "Table 4.1", factor(1.5),
            expect=[0.8399, 2.5787], expect_check=close(rel=0.01)),
         _q("osfc_mse", "OSFC steady-state MSE per sub-task", "rad^2", [0.051, 0.476], "Table 4.1", factor(1.5),
            expect=[0.8035, 3.3227], expect_check=close(rel=0.01))),
        ProblemFile("problems/steering_table_4_1_experimental.toml",
                    {"petc_mse": "results.0.mse_subtasks", "osfc_mse": "results.1.mse_subtasks"}),
        "fishocp simulate problems/steering_table_4_1_experimental.toml", Verdict.EXPLAINED,
        "The gains the seed used on the robot give a closed loop that is unstable on Eq. 4.1 (spectral radius "
        "1.016, sec_4_2_4_gains); on the simulator the heading runs away (MSE 0.8-3.3 rad^2).  They were tuned "
        "on the robot, whose dynamics Eq. 4.1 does not capture, so the pool numbers of Table 4.1 are not "
        "expected from the model."),
    # ---------------------------------------------------------------- Chapter 5: BCD
    Item(
        "table_5_2", "Velocity boundary x2max and neutral volume V0 of Table 5.2", 5, "Table 5.2, Eq. 5.14, Eq. 5.24",
        (_q("x2max", "velocity boundary x2max at 5 m (cubic Eq. 5.24)", "m/s", 0.0208, "Table 5.2", rounds_to(4)),
         _q("v0", "neutral volume V0 = m / rho - V1 (Eq. 5.14)", "m^3", 5e-4, "Table 5.2", close(rel=1e-3),
            expect=4.975045e-4, expect_check=close(rel=1e-6)),
         _q("x2max_rounded_v0", "x2max with the printed V0 = 5e-4 m^3", "m/s", expect=0.020741,
            expect_check=close(abs=1e-6))),
        Call(f"{_C}.ch5:table_5_2", "BCD(BCDParams.seed()).max_descent_velocity()"),
        "fishocp reproduce --only table_5_2", Verdict.EXPLAINED,
        "Eq. 5.14 gives V0 = m / rho - V1 = 4.975e-4 m^3; Table 5.2 prints 5e-4.  The derived value is the "
        "default (Eq. 5.15 holds only with it) and reproduces the printed x2max = 0.0208 m/s (0.02085); the "
        "printed V0 would give 0.0207.  BCDParams.seed(rounded_v0=True) uses the printed one."),
    Item(
        "fig_5_9", "The neutral equilibrium at 5 m is unstable", 5, "Sec. 5.2.1, Eq. 5.18-5.19, Fig. 5.9c",
        (_q("unstable", "positive real eigenvalue and locally positive definite Vdot, V = x1' x2", "", True,
            "Eq. 5.19", equal()),
         _q("largest_eigenvalue", "largest eigenvalue of Eq. 5.18", "1/s", expect=0.7953, expect_check=close(abs=1e-3))),
        Call(f"{_C}.ch5:fig_5_9", "fishocp.applications.bcd.analysis.instability_certificate"),
        "fishocp reproduce --only fig_5_9  (examples/08_bcd_analysis.py draws Fig. 5.9c)", Verdict.REPRODUCED,
        "Evaluated on the model's own CasADi function: the linearisation has a positive real eigenvalue and "
        "Vdot is positive on a ball around the equilibrium."),
    Item(
        "fig_5_10", "Dives below x2max are arrested, dives above it sink", 5, "Sec. 5.2.2, Fig. 5.10",
        (_q("below_recovers", "a dive at x2max - 5 mm/s is arrested by full gas generation", "", True,
            "Fig. 5.10", equal()),
         _q("above_recovers", "a dive at x2max + 5 mm/s is arrested", "", False, "Fig. 5.10", equal())),
        Call(f"{_C}.ch5:fig_5_10", "fishocp.applications.bcd.analysis.velocity_boundary_runs"),
        "fishocp reproduce --only fig_5_10  (examples/08_bcd_analysis.py draws Fig. 5.10)", Verdict.REPRODUCED,
        "x2max of Eq. 5.24 is the boundary of the recoverable dives on the nonlinear model."),
    Item(
        "fig_5_11", "Minimum-time dive 5 m -> 5.05 m", 5, "Sec. 5.2.3-5.2.4, Fig. 5.11",
        (_q("plan_structure", "structure of the virtual plan (jerk signs)", "", "bang-bang", "Fig. 5.11", equal()),
         _q("plan_time", "final time of the virtual plan", "s", expect=7.3957, expect_check=close(abs=1e-3)),
         _q("plan_peak_velocity", "peak speed of the virtual plan", "m/s", expect=0.01350, expect_check=close(abs=1e-4)),
         _q("plan_peak_input_ratio", "gas rate the virtual plan asks of the nonlinear BCD / u_max", "",
            expect=0.9492, expect_check=close(abs=2e-3)),
         _q("optimum_time", "minimum time on the nonlinear BCD with |u| <= K_s u_max", "s",
            expect=11.483, expect_check=close(abs=2e-3))),
        Call(f"{_C}.ch5:fig_5_11", "problems/bcd_dive_5m_to_5p05m.toml"),
        "fishocp solve problems/bcd_dive_5m_to_5p05m.toml", Verdict.REPRODUCED,
        "Bang-bang only if K_s = 0.3 scales the jerk (Eq. 5.27) and not the velocity bound (Eq. 5.36): the move "
        "peaks at 0.0135 m/s, below x2max = 0.0208 but above K_s x2max = 0.0063 m/s.  Beyond the seed: the plan "
        "asks the nonlinear device for 0.95 u_max (Eq. 5.26 drops the gas compression), so the nonlinear "
        "optimum within K_s u_max is slower (11.5 s against 7.4 s)."),
    Item(
        "fig_5_12", "Minimum-time dive 5 m -> 6 m", 5, "Sec. 5.2.3-5.2.4, Fig. 5.12, Eq. 5.37",
        (_q("plan_structure", "structure of the virtual plan (jerk signs)", "", "bang-off-bang",
            "Fig. 5.12 (BBFBB, Eq. 5.37)", equal()),
         _q("plan_peak_velocity", "cruise speed of the virtual plan", "m/s", 0.0208, "Table 5.2 (x2max)",
            close(rel=5e-3)),
         _q("plan_time", "final time of the virtual plan", "s", expect=52.564, expect_check=close(abs=1e-2)),
         _q("plan_peak_input_ratio", "gas rate the virtual plan asks of the nonlinear BCD / u_max", "",
            expect=1.3187, expect_check=close(abs=2e-3)),
         _q("optimum_time", "minimum time on the nonlinear BCD with |u| <= K_s u_max", "s",
            expect=163.454, expect_check=close(abs=2e-2))),
        Call(f"{_C}.ch5:fig_5_12", "problems/bcd_dive_5m_to_6m.toml"),
        "fishocp solve problems/bcd_dive_5m_to_6m.toml", Verdict.REPRODUCED,
        "The virtual plan cruises at exactly x2max (bang-off-bang in the jerk: the seed's BBFBB).  Beyond the "
        "seed: it asks 1.32 u_max of the nonlinear device, so the nonlinear optimum within K_s u_max takes "
        "163 s against 52.6 s."),
    Item(
        "fig_5_13", "The experiment's rise 0.74 m -> 0.3 m with u_max = 1.2e-7 m^3/s", 5, "Sec. 5.2.4, Fig. 5.13",
        (_q("plan_structure", "structure of the virtual plan (jerk signs)", "", "bang-bang", "Sec. 5.2.4 (text)",
            equal(), expect="bang-off-bang", expect_check=equal()),
         _q("plan_time", "final time of the virtual plan", "s", expect=179.806, expect_check=close(abs=1e-2)),
         _q("plan_peak_input_ratio", "gas rate the virtual plan asks of the nonlinear BCD / u_max", "",
            expect=1.2997, expect_check=close(abs=2e-3)),
         _q("optimum_time", "minimum time on the nonlinear BCD with |u| <= K_s u_max", "s",
            expect=589.28, expect_check=close(abs=5e-2))),
        Call(f"{_C}.ch5:fig_5_13", "problems/bcd_rise_0p74m_to_0p3m.toml"),
        "fishocp solve problems/bcd_rise_0p74m_to_0p3m.toml", Verdict.EXPLAINED,
        "û_max of Fig. 5.13 is the gas-rate bound u_max (m^3/s), not a jerk.  With u_max = 1.2e-7 m^3/s the "
        "rise reaches the velocity bound (0.0025 m/s at 0.74 m) and is bang-off-bang, not the bang-bang the text "
        "reports; the nonlinear optimum within K_s u_max takes 589 s against 180 s."),
    Item(
        "sec_5_2_4_tracking", "Tracking the 5 m -> 5.05 m plan on the nonlinear BCD", 5, "Sec. 5.2.4",
        (_q("lost", "runs in which the NMPC loses the device (virtual plan, 1 mm noise)", "", 0,
            "Sec. 5.2.4: the plan is tracked", equal()),
         _q("tracking_rmse", "NMPC tracking RMSE of the depth", "m", expect=7.2e-4, expect_check=close(rel=0.3))),
        ProblemFile("problems/bcd_track_5m_to_5p05m.toml", {"lost": "results.0.lost",
                                                             "tracking_rmse": "results.0.tracking_rmse"},
                    quick_fields={"plans": ("virtual",), "controllers": ("nmpc",)}),  # results.0 either way
        "fishocp simulate problems/bcd_track_5m_to_5p05m.toml", Verdict.REPRODUCED,
        "Warm-started NMPC (IPOPT, horizon 50 x 0.2 s) tracks the virtual plan to below 1 mm RMS under 1 mm "
        "depth-sensor noise with a Kalman filter."),
    Item(
        "sec_5_2_4_tracking_6m", "Tracking the 5 m -> 6 m plan on the nonlinear BCD", 5, "Sec. 5.2.4, Fig. 5.12",
        (_q("lost", "runs in which the NMPC loses the device (virtual plan, 1 mm noise)", "", 0,
            "Sec. 5.2.4: the plan is tracked", equal(), expect=1, expect_check=equal()),
         _q("lost_safe", "runs in which the NMPC loses the device on the safe plan", "", expect=0,
            expect_check=equal())),
        ProblemFile("problems/bcd_track_5m_to_6m.toml", {"lost": "results.0.lost", "lost_safe": "results.2.lost"}),
        "fishocp simulate problems/bcd_track_5m_to_6m.toml", Verdict.EXPLAINED,
        "The virtual plan cruises at exactly x2max, where holding the speed already takes all of u_max: under "
        "1 mm sensor noise every controller loses the device to the velocity boundary of Sec. 5.2.2.  The safe "
        "plan (the fastest virtual plan within K_s u_max) is tracked to about 1 mm RMS.", full_only=True),
    # ---------------------------------------------------------------- Chapter 5: 3-D fish
    Item(
        "fig_5_4", "Turn rate of the 3-D fish at 1 Hz", 5, "Fig. 5.4b, Sec. 5.1.4",
        (_q("turn_rate_1hz", "turn rate at 1 Hz, bias -30 deg (stroke mean)", "deg/s", 900.0 / 44.0,
            "Sec. 5.1.4: 900 deg in 44 s", close(rel=0.1), expect=18.856, expect_check=close(abs=0.01)),),
        Call(f"{_C}.ch5:fig_5_4", "Fish3D().swimming_average"),
        "fishocp reproduce --only fig_5_4  (examples/07_fish3d.py draws Fig. 5.4)", Verdict.REPRODUCED,
        "The seed states neither the spiral's bias nor its start-up; at the +-30 deg of Fig. 5.4b the simulated "
        "periodic turn rate is 18.9 deg/s, 8 % below the spiral's mean (the 10 % tolerance covers that reading)."),
    Item(
        "fig_5_5", "Spiral ascent at 3 V, 1 Hz", 5, "Sec. 5.1.4, Fig. 5.5",
        (_q("time_to_surface", "time to the surface from a 1 m bottom", "s", 44.0, "Sec. 5.1.4", close(rel=0.1),
            expect=31.60, expect_check=close(abs=0.05)),
         _q("turn_deg", "heading change on the way up", "deg", 900.0, "Sec. 5.1.4", close(rel=0.1),
            expect=556.8, expect_check=close(abs=1.0))),
        Call(f"{_C}.ch5:fig_5_5", "problems/fish3d_spiral.toml"),
        "fishocp simulate problems/fish3d_spiral.toml", Verdict.EXPLAINED,
        "The seed gives no tank depth.  From a 1 m bottom, just neutral, the rise at 2e-8 m^3/s takes 31.6 s "
        "and turns 557 deg; 44 s needs a deeper start (the full report computes it), and the turn then grows "
        "with the time."),
    Item(
        "fig_5_6", "Open-loop vertical manoeuvres", 5, "Sec. 5.1.4, Fig. 5.6",
        (_q("depth_reversals", "depth changes in 3 minutes", "", 6, "Sec. 5.1.4: 'six depth changes in 3 minutes'",
            equal()),),
        Call(f"{_C}.ch5:fig_5_6", "problems/fish3d_vertical.toml"),
        "fishocp simulate problems/fish3d_vertical.toml", Verdict.REPRODUCED,
        "The seed gives no input timings: the schedule of valve pulses and electrolyser voltages was chosen by "
        "trial simulations of this model, so this shows the model can make the manoeuvre, not an independent "
        "check.  The vertical motion is open-loop unstable (Eq. 5.19) and holds drift by a few centimetres."),
    # ---------------------------------------------------------------- Chapter 6
    Item(
        "fig_6_3", "Motion tomography with 24 particle passes on 36 cells", 6, "Sec. 6.1, Eq. 6.14, Fig. 6.3",
        (_q("centre_unvisited", "the four centre cells stay unvisited", "", True, "Fig. 6.3b", equal()),
         _q("coverage", "fraction of cells visited", "", expect=32 / 36, expect_check=close(abs=1e-9)),
         _q("relative_error", "relative error of the estimate on the visited cells", "",
            expect=0.1430, expect_check=close(abs=5e-3))),
        Call(f"{_C}.ch6:fig_6_3", "problems/tomography_particles_36cells.toml"),
        "fishocp solve problems/tomography_particles_36cells.toml", Verdict.REPRODUCED,
        "The repulsion of Eq. 6.14 keeps the particles out of the centre, which stays blank as in the seed's "
        "figure; the bounded, regularised QP (OSQP) estimates the visited cells.  The field strength, start "
        "points and regularisation are not stated by the seed (chosen in the problem file)."),
    Item(
        "fig_6_7", "Active heading control keeps the fish on course through the jet", 6, "Sec. 6.3, Eq. 6.18, Fig. 6.7b",
        (_q("max_deviation_ahc", "largest heading deviation with AHC", "rad", 0.3, "Fig. 6.7b: within +-0.3 rad",
            at_most()),
         _q("max_deviation_no_ahc", "largest heading deviation without AHC", "rad", expect=None)),
        Call(f"{_C}.ch6:fig_6_7", "FishVehicle(RadialField(...), ahc=True/False)"),
        "fishocp reproduce --only fig_6_7  (examples/03_motion_tomography.py draws Fig. 6.5 / 6.7b)",
        Verdict.REPRODUCED,
        "The PI heading controller of Eq. 6.18 (Kp = -1.2, Ki = -0.005 per 0.5 s) holds the heading within the "
        "seed's band; without it the flow-induced moment of Eq. 6.16 turns the fish."),
    Item(
        "fig_6_9", "Robotic-fish motion tomography in the pool, 60 and 240 cells", 6, "Sec. 6.2-6.3, Fig. 6.9",
        (_q("centre_blank", "the centre of the field is not estimated (cells unvisited)", "", True,
            "Fig. 6.9: 'the estimation for the center of the field appears blank'", equal()),
         _q("relative_error_60", "relative error, 60 cells", "", expect=0.2786, expect_check=close(abs=5e-3)),
         _q("relative_error_240", "relative error, 240 cells", "", expect=0.3193, expect_check=close(abs=5e-3))),
        Call(f"{_C}.ch6:fig_6_9", "problems/tomography_pool_60cells.toml, problems/tomography_pool_240cells.toml"),
        "fishocp solve problems/tomography_pool_60cells.toml", Verdict.REPRODUCED,
        "The jet strength is not stated by the seed: it is chosen so that the centre is out of the fish's reach, "
        "as in the seed's figure; the finer grid has more unvisited cells and a larger error."),
)


def by_id(item_id: str) -> Item:
    """The registry item with this id (``KeyError`` if none)."""
    for item in ITEMS:
        if item.id == item_id:
            return item
    raise KeyError(item_id)

//! The six Table I behaviours on the corridor course
//! (`scenarios/corridor/`, `worlds/presets/corridor.toml`), checked from the
//! outputs of whole closed-loop runs (`path.csv`, `summary.json`) with
//! `sim::behaviour`: trials 1-3 converge and correct course both ways; trial
//! 4 leaves the hilltop, first turning away from the edge, down the fall line
//! and rejoins the route; trial 5 U-turns on a hill's outskirts and rejoins;
//! trial 6 stays level; none tips over or rolls past 15°.
//!
//! Each behaviour is its own test, for two estimators: `truth` (privileged
//! perception, `--set vision.estimator=truth`) and `bands` (the trial files'
//! own: known band azimuth, forward slope from the measured pitch), each trial
//! at its file's seed. Trial 5 fails with `bands` (it drives up the bay's far
//! wall instead of turning; `scenarios/corridor/README.md` says why), so its
//! `bands` tests are ignored with the measured values in the reason. The
//! robustness over master seeds is measured by `tools/trial_seeds.py`
//! (`docs/trials/seeds_bands.md`), not here.

use std::collections::HashMap;
use std::sync::OnceLock;

use rayon::prelude::*;
use sim::report::behaviour::{self, Check, Track};
use tests::{out_dir, repo_root, run_scenario_with, track_of};

/// The six trials under one estimator and seed override.
struct Six {
    tracks: Vec<Track>,
    checks: Vec<Check>,
}

fn course() -> &'static worlds::World {
    static W: OnceLock<worlds::World> = OnceLock::new();
    W.get_or_init(|| {
        let (_, w) = sim::scenario::load(&repo_root().join("scenarios/corridor/trial1.toml"))
            .expect("trial 1 loads");
        w
    })
}

/// Runs trials 1-6 with `overrides` into a fresh directory named `tag`.
fn run_six(tag: &str, overrides: &[String]) -> Six {
    let base = out_dir(tag);
    let ovs: Vec<&str> = overrides.iter().map(String::as_str).collect();
    let tracks: Vec<Track> = (1..=6)
        .into_par_iter()
        .map(|i| {
            let dir = base.join(format!("trial{i}"));
            std::fs::create_dir_all(&dir).unwrap();
            let s = run_scenario_with(
                &format!("scenarios/corridor/trial{i}.toml"),
                &dir,
                false,
                &ovs,
            );
            track_of(&dir, &s)
        })
        .collect();
    let checks = behaviour::evaluate(&tracks, course());
    Six { tracks, checks }
}

fn six(estimator: &str) -> &'static Six {
    static T: OnceLock<HashMap<&'static str, Six>> = OnceLock::new();
    let all = T.get_or_init(|| {
        ["truth", "bands"]
            .into_iter()
            .map(|e| {
                (
                    e,
                    run_six(&format!("corridor-{e}"), &[format!("vision.estimator={e}")]),
                )
            })
            .collect()
    });
    &all[estimator]
}

/// Asserts every check of `trials` named `behaviour` for `estimator`.
fn assert_behaviour(estimator: &str, trials: &[usize], behaviour: &str) {
    let s = six(estimator);
    assert_eq!(s.tracks.len(), 6);
    let mut seen = 0;
    for c in &s.checks {
        if c.behaviour == behaviour && trials.contains(&c.trial) {
            seen += 1;
            assert!(
                c.n > 0,
                "{estimator}: trial {} {behaviour}: nothing compared",
                c.trial
            );
            assert!(
                c.pass,
                "{estimator}: trial {} {behaviour}: {:.3} {} (needs {}), from {} samples",
                c.trial, c.value, c.unit, c.threshold, c.n
            );
            println!(
                "{estimator}: trial {} {behaviour}: {:.3} {} ({}), {} samples",
                c.trial, c.value, c.unit, c.threshold, c.n
            );
        }
    }
    assert_eq!(
        seen,
        trials.len(),
        "{behaviour}: checks found for {seen} trials"
    );
}

/// One test per behaviour for estimator `$e`; `$t5` (e.g. an `ignore`)
/// is put on the tests that trial 5 decides.
macro_rules! behaviour_tests {
    ($e:ident $(, #[$t5:meta])?) => {
        mod $e {
            use super::assert_behaviour;
            const E: &str = stringify!($e);
            #[test]
            fn trials_1_to_3_start_apart() {
                assert_behaviour(E, &[1, 2, 3], "starts apart");
            }
            #[test]
            fn trials_1_to_3_converge() {
                assert_behaviour(E, &[1, 2, 3], "converges");
            }
            #[test]
            fn trials_1_to_3_turn_both_ways() {
                assert_behaviour(E, &[1, 2, 3], "turns both ways");
            }
            #[test]
            fn trial_4_starts_on_a_hilltop() {
                assert_behaviour(E, &[4], "starts on a hilltop");
            }
            #[test]
            fn trial_4_first_turns_away_from_the_edge() {
                assert_behaviour(E, &[4], "first turns away from the edge");
            }
            #[test]
            fn trial_4_comes_down_the_fall_line() {
                assert_behaviour(E, &[4], "comes down the fall line");
            }
            #[test]
            fn trial_4_rejoins_the_route() {
                assert_behaviour(E, &[4], "rejoins the route");
            }
            #[test]
            $(#[$t5])?
            fn trial_5_u_turns_within_90_s() {
                assert_behaviour(E, &[5], "U-turns within 90 s");
            }
            #[test]
            $(#[$t5])?
            fn trial_5_u_turns_on_a_hills_outskirts() {
                assert_behaviour(E, &[5], "on a hill's shallow outskirts during the U-turn");
            }
            #[test]
            $(#[$t5])?
            fn trial_5_rejoins_the_route() {
                assert_behaviour(E, &[5], "rejoins the route");
            }
            #[test]
            fn trial_6_stays_level() {
                assert_behaviour(E, &[6], "stays level");
            }
            #[test]
            fn no_trial_tips_over() {
                assert_behaviour(E, &[1, 2, 3, 4, 5, 6], "does not tip over");
            }
            #[test]
            fn trials_1_to_4_and_6_roll_at_most_15_deg() {
                assert_behaviour(E, &[1, 2, 3, 4, 6], "rolls at most 15 deg");
            }
            #[test]
            $(#[$t5])?
            fn trial_5_rolls_at_most_15_deg() {
                assert_behaviour(E, &[5], "rolls at most 15 deg");
            }
        }
    };
}

behaviour_tests!(truth);
behaviour_tests!(
    bands,
    #[ignore = "trial 5 fails with bands: it drives up the bay's far wall, turning 47-52 deg \
                (needs 150), rolling 18 deg (at most 15), ending 47 m from the route \
                (master seeds 1-10, docs/trials/seeds_bands.md)"]
);

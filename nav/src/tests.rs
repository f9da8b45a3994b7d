//! Unit and property tests of the controller: loading, grid reduction, mirror
//! symmetry, coverage, behaviour in the paper's situations, missing inputs.

use super::*;
use proptest::prelude::*;

fn inputs(rows: [[f64; 4]; 3]) -> [Option<f64>; N_INPUTS] {
    let mut out = [None; N_INPUTS];
    for r in 0..3 {
        for c in 0..4 {
            out[r * 4 + c] = Some(rows[r][c]);
        }
    }
    out
}

#[test]
fn paper_has_seven_rules_and_seven_generated_mirrors() {
    let c = Controller::paper();
    assert_eq!(c.rules().len(), 14);
    for (i, r) in c.rules().iter().enumerate() {
        if i < 7 {
            assert!(!r.generated);
            assert_eq!(r.mirror, i + 7);
            assert!(r.intent.len() > 20, "rule {i} needs an intent comment");
        } else {
            assert!(r.generated);
            assert_eq!(r.mirror, i - 7);
        }
    }
    // All 14 are distinct.
    for i in 0..14 {
        for j in 0..i {
            assert_ne!(c.rules()[i].text, c.rules()[j].text);
        }
    }
    assert_eq!(c.output_range_deg_s(), (-20.0, 20.0));
    assert_eq!(c.output_name(), "yaw_rate_deg_s");
}

#[test]
fn mirror_text_swaps_columns_signs_and_turn() {
    let c = Controller::paper();
    let r = &c.rules()[1 + 7];
    assert_eq!(
        r.text,
        "if s_r2_c1 is NegativeSloped or s_r2_c0 is NegativeSloped then yaw_rate_deg_s is Right"
    );
}

#[test]
fn every_term_combination_fires_a_rule() {
    let c = Controller::paper();
    assert_eq!(c.uncovered_combination(), None);
    // The search can fail: the straight rule alone leaves most combinations uncovered.
    let only_straight = PAPER_FLL
        .lines()
        .filter(|l| !l.trim_start().starts_with("rule:") || l.contains("is Straight"))
        .collect::<Vec<_>>()
        .join("\n");
    let c1 = Controller::from_fll(&only_straight).expect("loads");
    assert_eq!(c1.rules().len(), 2);
    let hole = c1.uncovered_combination().expect("a hole");
    assert!(hole.iter().any(|(_, t)| t != "Flat"), "{hole:?}");
    // And a hole really fires nothing.
    let mut x = [Some(0.0); N_INPUTS];
    for (name, term) in &hole {
        let i = input_index(name).expect("name");
        x[i] = Some(match term.as_str() {
            "NegativeSteep" => -40.0,
            "NegativeSloped" => -10.0,
            "Flat" => 0.0,
            "PositiveSloped" => 10.0,
            _ => 40.0,
        });
    }
    let d = c1.evaluate(&x);
    assert!(d.fired.is_empty());
    assert_eq!(d.yaw_rate_deg_s, 0.0);
}

#[test]
fn all_flat_goes_exactly_straight() {
    let c = Controller::paper();
    let d = c.evaluate(&inputs([[0.0; 4]; 3]));
    assert_eq!(d.yaw_rate_deg_s, 0.0);
    let idx: Vec<usize> = d.fired.iter().map(|f| f.index).collect();
    assert_eq!(idx, vec![6, 13]);
    // Small noise stays near straight.
    let d = c.evaluate(&inputs([
        [1.0, -2.0, 2.5, -1.0],
        [0.5, 1.5, -2.0, 2.0],
        [-1.0, 2.0, -2.5, 1.0],
    ]));
    assert!(d.yaw_rate_deg_s.abs() < 0.5, "{}", d.yaw_rate_deg_s);
}

#[test]
fn hill_ahead_right_turns_left_and_ahead_left_turns_right() {
    let c = Controller::paper();
    // Hill ahead-right: positive slopes in the right columns.
    let right = inputs([
        [0.0, 0.0, 4.0, 14.0],
        [0.0, 0.0, 3.0, 10.0],
        [0.0, 0.0, 0.0, 5.0],
    ]);
    let y = c.evaluate(&right).yaw_rate_deg_s;
    assert!(y > 2.0, "{y}");
    // Hill ahead-left: negative slopes in the left columns.
    let left = inputs([
        [-14.0, -4.0, 0.0, 0.0],
        [-10.0, -3.0, 0.0, 0.0],
        [-5.0, 0.0, 0.0, 0.0],
    ]);
    let y = c.evaluate(&left).yaw_rate_deg_s;
    assert!(y < -2.0, "{y}");
}

#[test]
fn on_a_hillside_turns_into_the_fall_line() {
    let c = Controller::paper();
    // Terrain rising to the right everywhere in the near rows: downhill is left.
    let up_right = inputs([
        [8.0, 9.0, 9.0, 10.0],
        [15.0, 16.0, 16.0, 17.0],
        [20.0, 20.0, 21.0, 22.0],
    ]);
    let y = c.evaluate(&up_right).yaw_rate_deg_s;
    assert!(y > 12.0, "{y}");
    let down_right = inputs([
        [-8.0, -9.0, -9.0, -10.0],
        [-15.0, -16.0, -16.0, -17.0],
        [-20.0, -20.0, -21.0, -22.0],
    ]);
    let y = c.evaluate(&down_right).yaw_rate_deg_s;
    assert!(y < -12.0, "{y}");
    // Pointing down the fall line the slope across the view is ~0: straight.
    let y = c.evaluate(&inputs([[0.5; 4]; 3])).yaw_rate_deg_s;
    assert!(y.abs() < 0.1, "{y}");
}

#[test]
fn on_a_hilltop_turns_away_from_the_edge() {
    let c = Controller::paper();
    // Flat apex, the right side falls away (terrain descends to the right).
    let edge_right = inputs([
        [0.0, 0.0, -6.0, -14.0],
        [0.0, 0.0, 0.0, -10.0],
        [0.0, 0.0, -1.0, -8.0],
    ]);
    let y = c.evaluate(&edge_right).yaw_rate_deg_s;
    assert!(y > 2.0, "{y}");
    let edge_left = inputs([
        [14.0, 6.0, 0.0, 0.0],
        [10.0, 0.0, 0.0, 0.0],
        [8.0, 1.0, 0.0, 0.0],
    ]);
    let y = c.evaluate(&edge_left).yaw_rate_deg_s;
    assert!(y < -2.0, "{y}");
}

#[test]
fn near_rows_weigh_more_than_far_rows() {
    let c = Controller::paper();
    let far = inputs([[0.0, 0.0, 20.0, 20.0], [0.0; 4], [0.0; 4]]);
    let mid = inputs([[0.0; 4], [0.0, 0.0, 20.0, 20.0], [0.0; 4]]);
    let near = inputs([[0.0; 4], [0.0; 4], [0.0, 0.0, 20.0, 20.0]]);
    let (yf, ym, yn) = (
        c.evaluate(&far).yaw_rate_deg_s,
        c.evaluate(&mid).yaw_rate_deg_s,
        c.evaluate(&near).yaw_rate_deg_s,
    );
    assert!(
        0.0 < yf && yf < ym && ym < yn,
        "far {yf} mid {ym} near {yn}"
    );
}

#[test]
fn missing_inputs_take_no_part() {
    let c = Controller::paper();
    let d = c.evaluate(&[None; N_INPUTS]);
    assert_eq!(d.yaw_rate_deg_s, 0.0);
    assert!(d.fired.is_empty());
    // Only a steep near-right cell is seen: the command is the hard left turn,
    // not diluted by an invented "flat" elsewhere.
    let mut seen = [None; N_INPUTS];
    seen[11] = Some(25.0);
    let y_missing = c.evaluate(&seen).yaw_rate_deg_s;
    let mut imputed = [Some(0.0); N_INPUTS];
    imputed[11] = Some(25.0);
    let y_imputed = c.evaluate(&imputed).yaw_rate_deg_s;
    assert!(y_missing > 14.0, "{y_missing}");
    assert!(y_missing > y_imputed, "{y_missing} vs {y_imputed}");
    // NaN counts as missing.
    let mut nan = seen;
    nan[0] = Some(f64::NAN);
    assert_eq!(c.evaluate(&nan), c.evaluate(&seen));
}

#[test]
fn grid_reduces_to_block_averages_without_the_top_row() {
    let c = Controller::paper();
    let mut cells = vec![None; 64];
    for r in 0..8 {
        for col in 0..8 {
            cells[r * 8 + col] = Some((r * 8 + col) as f64 * 0.1);
        }
    }
    // Block (row 1, col 0) = grid rows 2..4, cols 0..2; drop one cell.
    cells[2 * 8] = None;
    // Block (row 3, col 3) empty.
    for (r, col) in [(6, 6), (6, 7), (7, 6), (7, 7)] {
        cells[r * 8 + col] = None;
    }
    // Top rows are ignored, even if garbage-free values change.
    cells[0] = Some(80.0);
    let g = SlopeGrid {
        rows: 8,
        cols: 8,
        slopes_deg: cells,
    };
    let x = c.inputs_from_grid(&g).expect("grid");
    assert!(
        (x[0].expect("block") - (1.7 + 2.4 + 2.5) / 3.0).abs() < 1e-12,
        "{x:?}"
    );
    assert!((x[1].expect("block") - (1.8 + 1.9 + 2.6 + 2.7) / 4.0).abs() < 1e-12);
    assert_eq!(x[11], None);
    assert!((x[10].expect("block") - (5.2 + 5.3 + 6.0 + 6.1) / 4.0).abs() < 1e-12);
    // Other sizes divisible by 4.
    let g = SlopeGrid {
        rows: 4,
        cols: 12,
        slopes_deg: (0..48).map(|k| Some(k as f64)).collect(),
    };
    let x = c.inputs_from_grid(&g).expect("grid");
    assert_eq!(x[0], Some(13.0));
    assert_eq!(x[3], Some(22.0));
    // Bad shapes and values are errors, not panics.
    let bad = SlopeGrid {
        rows: 6,
        cols: 8,
        slopes_deg: vec![None; 48],
    };
    assert!(matches!(
        c.inputs_from_grid(&bad),
        Err(NavError::GridShape { .. })
    ));
    let bad = SlopeGrid {
        rows: 8,
        cols: 8,
        slopes_deg: vec![None; 63],
    };
    assert!(matches!(
        c.inputs_from_grid(&bad),
        Err(NavError::GridShape { .. })
    ));
    let bad = SlopeGrid {
        rows: 0,
        cols: 0,
        slopes_deg: vec![],
    };
    assert!(matches!(
        c.inputs_from_grid(&bad),
        Err(NavError::GridShape { .. })
    ));
    let mut v = vec![Some(0.0); 64];
    v[20] = Some(f64::INFINITY);
    let bad = SlopeGrid {
        rows: 8,
        cols: 8,
        slopes_deg: v,
    };
    assert_eq!(
        c.inputs_from_grid(&bad),
        Err(NavError::NonFiniteSlope {
            row: 2,
            col: 4,
            value: f64::INFINITY
        })
    );
}

#[test]
fn evaluate_grid_is_reduce_then_evaluate() {
    let c = Controller::paper();
    let g = SlopeGrid {
        rows: 8,
        cols: 8,
        slopes_deg: (0..64)
            .map(|k| {
                if k % 7 == 0 {
                    None
                } else {
                    Some(((k * 37) % 41) as f64 - 20.0)
                }
            })
            .collect(),
    };
    let x = c.inputs_from_grid(&g).expect("grid");
    assert_eq!(c.evaluate_grid(&g).expect("grid"), c.evaluate(&x));
}

#[test]
fn input_term_names_the_dominant_set() {
    let c = Controller::paper();
    assert_eq!(c.input_term(0.0), "Flat");
    assert_eq!(c.input_term(9.0), "PositiveSloped");
    assert_eq!(c.input_term(-9.0), "NegativeSloped");
    assert_eq!(c.input_term(30.0), "PositiveSteep");
    assert_eq!(c.input_term(-300.0), "NegativeSteep");
    assert_eq!(c.input_term(f64::NAN), "Missing");
}

#[test]
fn slope_sets_are_configurable() {
    let c = Controller::paper();
    assert_eq!(
        c.with_slope_sets(&SlopeSetParams::default()).expect("same"),
        c
    );
    let wide = c
        .with_slope_sets(&SlopeSetParams {
            flat_full_deg: 6.0,
            sloped_full_deg: 10.0,
            steep_start_deg: 15.0,
            steep_full_deg: 25.0,
        })
        .expect("valid");
    assert_eq!(wide.input_term(5.0), "Flat");
    assert_eq!(c.input_term(5.0), "Flat"); // tie-free check below
    assert_eq!(c.input_term(6.0), "PositiveSloped");
    assert_eq!(wide.input_term(6.0), "Flat");
    let bad = SlopeSetParams {
        flat_full_deg: 5.0,
        sloped_full_deg: 4.0,
        ..SlopeSetParams::default()
    };
    assert_eq!(c.with_slope_sets(&bad), Err(NavError::BadBreakpoints(bad)));
}

#[test]
fn from_fll_rejects_bad_rule_bases_with_line_numbers() {
    // A rule that is its own mirror.
    let text = PAPER_FLL.replace(
        "rule: if s_r2_c2 is Flat and s_r2_c3 is Flat then yaw_rate_deg_s is Straight",
        "rule: if s_r2_c1 is Flat and s_r2_c2 is Flat then yaw_rate_deg_s is Straight",
    );
    let line = text
        .lines()
        .position(|l| l.contains("s_r2_c1 is Flat and s_r2_c2 is Flat"))
        .expect("line")
        + 1;
    match Controller::from_fll(&text) {
        Err(NavError::Parse { line: l, message }) => {
            assert_eq!(l, line);
            assert!(message.contains("own mirror"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    // Unknown term.
    let text = PAPER_FLL.replace("s_r2_c3 is Flat then", "s_r2_c3 is Level then");
    assert!(
        matches!(Controller::from_fll(&text), Err(NavError::Parse { message, .. }) if message.contains("Level"))
    );
    // The expanded export is refused by from_fll (mirrors already present).
    assert!(matches!(
        Controller::from_fll(&Controller::paper().to_fll()),
        Err(NavError::Parse { .. })
    ));
    // Sets that are not a partition.
    let text = PAPER_FLL.replace(
        "term: Flat Trapezoid -7.0 -3.0 3.0 7.0",
        "term: Flat Trapezoid -6.0 -3.0 3.0 6.0",
    );
    assert!(
        matches!(Controller::from_fll(&text), Err(NavError::Invalid(m)) if m.contains("partition"))
    );
    // Asymmetric sets.
    let text = PAPER_FLL.replace(
        "term: PositiveSteep Trapezoid 12.0 18.0 inf inf",
        "term: PositiveSteep Trapezoid 12.0 19.0 inf inf",
    );
    assert!(matches!(
        Controller::from_fll(&text),
        Err(NavError::Invalid(_))
    ));
    // No explicit default.
    let text = PAPER_FLL.replace("  default: 0.0\n", "  default: nan\n");
    assert!(matches!(
        Controller::from_fll(&text),
        Err(NavError::Parse { .. })
    ));
    // A centroid resolution that would stall every evaluation is refused,
    // naming its line; the limit itself is accepted.
    let line = PAPER_FLL
        .lines()
        .position(|l| l.contains("defuzzifier: Centroid 1000"))
        .expect("defuzzifier line")
        + 1;
    for huge in ["100001", "4294967296", "9223372036854775807"] {
        let text = PAPER_FLL.replace("Centroid 1000", &format!("Centroid {huge}"));
        match Controller::from_fll(&text) {
            Err(NavError::Parse { line: l, message }) => {
                assert_eq!(l, line, "{message}");
                assert!(message.contains("exceeds the limit"), "{message}");
            }
            other => panic!("resolution {huge}: {other:?}"),
        }
    }
    let at_limit = PAPER_FLL.replace(
        "Centroid 1000",
        &format!("Centroid {}", fll::MAX_RESOLUTION),
    );
    assert!(Controller::from_fll(&at_limit).is_ok());
}

#[test]
fn export_round_trips() {
    let c = Controller::paper();
    let text = c.to_fll();
    assert_eq!(
        text.lines()
            .filter(|l| l.trim_start().starts_with("rule:"))
            .count(),
        14
    );
    let back = Controller::from_fll_expanded(&text).expect("export loads");
    assert_eq!(back.rules().len(), 14);
    for (a, b) in c.rules().iter().zip(back.rules()) {
        assert_eq!(a.text, b.text);
        assert_eq!(a.mirror, b.mirror);
    }
    let mut rng = 12345u64;
    for _ in 0..200 {
        let mut x = [None; N_INPUTS];
        for v in &mut x {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            *v = Some(((rng >> 11) as f64 / (1u64 << 53) as f64) * 60.0 - 30.0);
        }
        assert_eq!(c.evaluate(&x), back.evaluate(&x));
    }
}

fn slope() -> impl Strategy<Value = Option<f64>> {
    prop_oneof![
        1 => Just(None),
        6 => (-40.0f64..40.0).prop_map(Some),
        2 => prop::sample::select(vec![-18.0, -12.0, -7.0, -3.0, 0.0, 3.0, 7.0, 12.0, 18.0]).prop_map(Some),
    ]
}

fn complete_slope() -> impl Strategy<Value = Option<f64>> {
    prop_oneof![
        4 => (-60.0f64..60.0).prop_map(Some),
        1 => prop::sample::select(vec![-18.0, -12.0, -7.0, -3.0, 0.0, 3.0, 7.0, 12.0, 18.0]).prop_map(Some),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn mirrored_inputs_give_exactly_the_negated_output(x in prop::array::uniform12(slope())) {
        let c = Controller::paper();
        let d = c.evaluate(&x);
        let m = c.evaluate(&Controller::mirror_inputs(&x));
        prop_assert_eq!(m.yaw_rate_deg_s, -d.yaw_rate_deg_s);
        if d.yaw_rate_deg_s != 0.0 {
            prop_assert_eq!(m.yaw_rate_deg_s.to_bits(), (-d.yaw_rate_deg_s).to_bits());
        }
        // The fired rules mirror one to one, with the same strengths.
        let mut a: Vec<(usize, u64)> = d.fired.iter().map(|f| (c.rules()[f.index].mirror, f.strength.to_bits())).collect();
        let mut b: Vec<(usize, u64)> = m.fired.iter().map(|f| (f.index, f.strength.to_bits())).collect();
        a.sort_unstable();
        b.sort_unstable();
        prop_assert_eq!(a, b);
    }

    #[test]
    fn mirrored_grids_give_exactly_the_negated_output(
        shape in prop::sample::select(vec![(8usize, 8usize), (4, 12), (8, 4), (12, 20)]),
        cells in prop::collection::vec(slope(), 240),
    ) {
        let (rows, cols) = shape;
        let c = Controller::paper();
        let g = SlopeGrid { rows, cols, slopes_deg: cells[..rows * cols].to_vec() };
        let mut m = g.clone();
        for r in 0..rows {
            for col in 0..cols {
                m.slopes_deg[r * cols + col] = g.slopes_deg[r * cols + (cols - 1 - col)].map(|x| -x);
            }
        }
        let xg = c.inputs_from_grid(&g).expect("grid");
        let xm = c.inputs_from_grid(&m).expect("grid");
        prop_assert_eq!(xm, Controller::mirror_inputs(&xg));
        let (yg, ym) = (c.evaluate(&xg).yaw_rate_deg_s, c.evaluate(&xm).yaw_rate_deg_s);
        prop_assert_eq!(ym, -yg);
    }

    #[test]
    fn complete_inputs_fire_a_rule_and_stay_in_range(x in prop::array::uniform12(complete_slope())) {
        let c = Controller::paper();
        let d = c.evaluate(&x);
        prop_assert!(!d.fired.is_empty());
        let (lo, hi) = c.output_range_deg_s();
        prop_assert!(d.yaw_rate_deg_s.is_finite() && lo <= d.yaw_rate_deg_s && d.yaw_rate_deg_s <= hi);
        prop_assert!(d.fired.iter().all(|f| f.strength > 0.0 && f.strength <= 1.0));
        prop_assert_eq!(c.yaw_rate_deg_s(&x), d.yaw_rate_deg_s);
    }

    #[test]
    fn any_inputs_stay_in_range(x in prop::array::uniform12(prop_oneof![Just(None), (-1e6f64..1e6).prop_map(Some)])) {
        let c = Controller::paper();
        let y = c.evaluate(&x).yaw_rate_deg_s;
        prop_assert!((-20.0..=20.0).contains(&y));
    }
}

#[test]
fn blind_frames_hold_the_previous_output() {
    assert!(
        !Controller::paper().lock_previous(),
        "the shipped rule base holds nothing"
    );
    let c = Controller::from_fll(&PAPER_FLL.replace("lock-previous: false", "lock-previous: true"))
        .expect("loads");
    assert!(c.lock_previous());
    let mut m = Memory::default();
    let blind = [None; N_INPUTS];
    // Before any output: the default.
    let d = c.evaluate_with(&blind, &mut m);
    assert_eq!((d.yaw_rate_deg_s, d.held), (0.0, false));
    let right = [
        0.0, 0.0, 10.0, 15.0, 0.0, 0.0, 10.0, 15.0, 0.0, 0.0, 10.0, 15.0,
    ]
    .map(Some);
    let turn = c.evaluate_with(&right, &mut m).yaw_rate_deg_s;
    assert!(turn > 1.0, "{turn}");
    for _ in 0..3 {
        let d = c.evaluate_with(&blind, &mut m);
        assert_eq!(d.yaw_rate_deg_s, turn);
        assert!(d.held && d.fired.is_empty());
    }
    // Partial evidence that fires a rule is used, not held.
    let mut some = blind;
    some[3] = Some(10.0);
    let d = c.evaluate_with(&some, &mut m);
    assert!(!d.held && !d.fired.is_empty());
    // Without memory (stateless call) a blind frame gives the default.
    assert_eq!(c.evaluate(&blind).yaw_rate_deg_s, 0.0);
    assert_eq!(c.yaw_rate_deg_s(&blind), 0.0);
    // The export carries lock-previous and loads back the same.
    let fll = c.to_fll();
    assert!(fll.contains("lock-previous: true"));
    let back = Controller::from_fll_expanded(&fll).expect("export loads");
    assert!(back.lock_previous());
    // lock-previous: false (the shipped rule base) gives the default.
    let off = Controller::paper();
    let mut m = Memory::default();
    off.evaluate_with(&right, &mut m);
    let d = off.evaluate_with(&blind, &mut m);
    assert_eq!((d.yaw_rate_deg_s, d.held), (0.0, false));
}

#[test]
fn a_bounded_hold_gives_the_default_after_its_limit() {
    let c = Controller::paper().with_lock_previous(true);
    assert!(c.lock_previous());
    assert_eq!(
        c,
        Controller::from_fll(&PAPER_FLL.replace("lock-previous: false", "lock-previous: true"))
            .expect("loads"),
        "with_lock_previous changes nothing else"
    );
    let blind = [None; N_INPUTS];
    let right = [
        0.0, 0.0, 10.0, 15.0, 0.0, 0.0, 10.0, 15.0, 0.0, 0.0, 10.0, 15.0,
    ]
    .map(Some);
    for limit in [0usize, 1, 3] {
        let mut m = Memory::with_hold_limit(limit);
        let turn = c.evaluate_with(&right, &mut m).yaw_rate_deg_s;
        assert!(turn > 1.0, "{turn}");
        for k in 0..limit {
            let d = c.evaluate_with(&blind, &mut m);
            assert!(
                d.held && d.yaw_rate_deg_s == turn,
                "limit {limit}, call {k}"
            );
        }
        // The limit reached: the default, and it stays so while blind.
        for _ in 0..2 {
            let d = c.evaluate_with(&blind, &mut m);
            assert_eq!((d.yaw_rate_deg_s, d.held), (0.0, false), "limit {limit}");
        }
        // A frame that fires a rule resets the count.
        c.evaluate_with(&right, &mut m);
        assert_eq!(m.blind_calls, 0);
        if limit > 0 {
            assert!(c.evaluate_with(&blind, &mut m).held);
        }
    }
    // The default memory is unbounded (fuzzylite's semantics).
    let mut m = Memory::default();
    let turn = c.evaluate_with(&right, &mut m).yaw_rate_deg_s;
    for _ in 0..1000 {
        assert_eq!(c.evaluate_with(&blind, &mut m).yaw_rate_deg_s, turn);
    }
}

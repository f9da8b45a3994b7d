//! Unit tests of the world model: validation, hill profile, surface queries,
//! ray casts against parry3d's `HeightField`, texture and backdrop.

use super::*;
use parry3d::query::{Ray, RayCast};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn hilly_spec() -> WorldSpec {
    WorldSpec {
        size_m: [40.0, 30.0],
        cell_m: 0.25,
        hills: vec![
            Hill {
                center_m: [12.0, 10.0],
                semi_axes_m: [6.0, 4.0],
                height_m: 3.0,
                rotation_rad: 0.4,
            },
            Hill {
                center_m: [28.0, 20.0],
                semi_axes_m: [5.0, 8.0],
                height_m: 2.0,
                rotation_rad: -0.9,
            },
            Hill {
                center_m: [20.0, 5.0],
                semi_axes_m: [3.0, 3.0],
                height_m: -1.0,
                rotation_rad: 0.0,
            },
        ],
        ..WorldSpec::default()
    }
}

/// parry3d heightfield of the same vertex heights, axis mapping
/// `parry = (x - sx/2, z, sy/2 - y)`; rows north → south, columns west → east.
fn parry_of(world: &World) -> parry3d::shape::HeightField {
    let (nx, ny) = world.vertex_counts();
    let h = world.vertex_heights_f32();
    let arr = parry3d::utils::Array2::from_fn(ny, nx, |i, j| h[(ny - 1 - i) * nx + j]);
    let [sx, sy] = world.size_m();
    parry3d::shape::HeightField::new(arr, parry3d::math::Vector::new(sx as f32, 1.0, sy as f32))
}

fn to_parry(world: &World, p: DVec3, is_point: bool) -> parry3d::math::Vector {
    let [sx, sy] = world.size_m();
    if is_point {
        parry3d::math::Vector::new((p.x - 0.5 * sx) as f32, p.z as f32, (0.5 * sy - p.y) as f32)
    } else {
        parry3d::math::Vector::new(p.x as f32, p.z as f32, -p.y as f32)
    }
}

#[test]
fn rejects_bad_specs() {
    let bad = |f: &dyn Fn(&mut WorldSpec)| {
        let mut s = hilly_spec();
        f(&mut s);
        World::new(s).unwrap_err()
    };
    assert!(matches!(
        bad(&|s| s.cell_m = 0.0),
        WorldError::OutOfRange { .. }
    ));
    assert!(matches!(
        bad(&|s| s.size_m[1] = -3.0),
        WorldError::OutOfRange { .. }
    ));
    assert!(matches!(
        bad(&|s| s.size_m[0] = f64::NAN),
        WorldError::NonFinite { .. }
    ));
    assert!(
        matches!(bad(&|s| s.hills[1].semi_axes_m[0] = 0.0), WorldError::OutOfRange { ref field, .. } if field == "hills[1].semi_axes_m[0]")
    );
    assert!(matches!(
        bad(&|s| s.hills[0].height_m = f64::INFINITY),
        WorldError::NonFinite { .. }
    ));
    assert!(matches!(
        bad(&|s| s.size_m[0] = 40.1),
        WorldError::NotMultipleOfCell { axis: 0, .. }
    ));
    assert!(matches!(
        bad(&|s| s.texture.stripe_period_max_m = 0.1),
        WorldError::OutOfRange { .. }
    ));
    assert!(matches!(
        bad(&|s| s.backdrop.ambient = 1.5),
        WorldError::OutOfRange { .. }
    ));
    let e = bad(&|s| {
        s.base = Some(HeightGrid {
            nx: 10,
            ny: 10,
            heights_m: vec![0.0; 100],
        })
    });
    assert_eq!(
        e,
        WorldError::BaseGridSize {
            expected_nx: 161,
            expected_ny: 121,
            got_nx: 10,
            got_ny: 10
        }
    );
    assert!(e.to_string().contains("161 x 121"));
    // Within 1% of a cell rounds.
    let mut s = hilly_spec();
    s.size_m[0] = 40.001;
    let w = World::new(s).unwrap();
    assert_eq!(w.size_m()[0], 40.0);
    assert_eq!(w.vertex_counts(), (161, 121));
}

#[test]
fn hill_profile_and_max_slope() {
    let h = Hill {
        center_m: [5.0, 5.0],
        semi_axes_m: [4.0, 2.0],
        height_m: 2.0,
        rotation_rad: std::f64::consts::FRAC_PI_2,
    };
    assert_eq!(h.height_at(5.0, 5.0), 2.0);
    // Rotated 90°: the 4 m axis runs along y.
    assert!(h.height_at(5.0, 8.9) > 0.0);
    assert_eq!(h.height_at(7.1, 5.0), 0.0);
    let mut max_slope: f64 = 0.0;
    for k in 0..4000 {
        let x = 5.0 + k as f64 * 0.0005;
        let s = (h.height_at(x + 1e-5, 5.0) - h.height_at(x - 1e-5, 5.0)) / 2e-5;
        max_slope = max_slope.max(s.abs());
    }
    assert!((max_slope.atan() - h.max_slope_rad()).abs() < 1e-4);
}

#[test]
fn surface_queries_are_consistent() {
    let w = World::new(hilly_spec()).unwrap();
    let (nx, ny) = w.vertex_counts();
    for (ix, iy) in [(0, 0), (48, 40), (nx - 1, ny - 1), (100, 3)] {
        let x = ix as f64 * 0.25;
        let y = iy as f64 * 0.25;
        assert_eq!(w.height_m(x, y).unwrap(), w.vertex_height_m(ix, iy));
    }
    assert!(w.height_m(-0.01, 3.0).is_none());
    assert!(w.height_m(3.0, 30.01).is_none());
    // Level ground far from hills is exactly level.
    assert_eq!(w.height_m(2.0, 28.0), Some(0.0));
    assert_eq!(w.normal(2.0, 28.0), Some(DVec3::Z));
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..2000 {
        let x = rng.random_range(0.0..40.0);
        let y = rng.random_range(0.0..30.0);
        let h = w.height_m(x, y).unwrap();
        // Continuity: tiny steps change the height little.
        let h2 = w.height_m((x + 1e-7).min(40.0), y).unwrap();
        assert!((h - h2).abs() < 1e-5);
        // Vertical ray hits at the queried height.
        let hit = w
            .raycast(DVec3::new(x, y, 10.0), DVec3::new(0.0, 0.0, -1.0), 100.0)
            .unwrap();
        assert!((hit.point.z - h).abs() < 1e-9, "{} vs {h}", hit.point.z);
        let n = w.normal(x, y).unwrap();
        assert!((n.length() - 1.0).abs() < 1e-12 && n.z > 0.0);
        // The slope along the gradient equals the normal's tilt.
        let g = w.gradient(x, y).unwrap();
        if g.length() > 1e-6 {
            let s = w.slope_along_rad(x, y, g).unwrap();
            assert!((s - n.z.acos()).abs() < 1e-9);
            let s_back = w.slope_along_rad(x, y, -g).unwrap();
            assert!((s + s_back).abs() < 1e-12);
        }
        // The hill formula is reproduced at vertices.
    }
    let spec = hilly_spec();
    let expect: f64 = spec.hills.iter().map(|h| h.height_at(12.0, 10.0)).sum();
    assert!((w.height_m(12.0, 10.0).unwrap() - expect).abs() < 1e-6);
}

#[test]
fn slope_on_a_tilted_base_grid() {
    let (nx, ny) = (41, 21);
    let mut heights_m = Vec::new();
    for iy in 0..ny {
        for ix in 0..nx {
            heights_m.push(0.1 * ix as f64 - 0.05 * iy as f64);
        }
    }
    let spec = WorldSpec {
        size_m: [40.0, 20.0],
        cell_m: 1.0,
        base: Some(HeightGrid { nx, ny, heights_m }),
        ..WorldSpec::default()
    };
    let w = World::new(spec).unwrap();
    let s = w.slope_along_rad(10.3, 7.7, DVec2::X).unwrap();
    assert!((s - 0.1f64.atan()).abs() < 1e-6);
    let s = w.slope_along_rad(10.3, 7.7, DVec2::new(0.0, 2.0)).unwrap();
    assert!((s + 0.05f64.atan()).abs() < 1e-6);
    assert!((w.height_m(10.5, 7.5).unwrap() - (1.05 - 0.375)).abs() < 1e-6);
}

/// Fraction of random rays (a third grazing) whose hit/miss and `t` agree
/// with parry within `rel_tol`.
fn parry_agreement(cell_m: f64, rel_tol: f64) -> f64 {
    let w = World::new(WorldSpec {
        cell_m,
        ..hilly_spec()
    })
    .unwrap();
    let hf = parry_of(&w);
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let n = 20_000;
    let mut agree = 0;
    let mut hits = 0;
    for k in 0..n {
        let o = DVec3::new(
            rng.random_range(-5.0..45.0),
            rng.random_range(-5.0..35.0),
            rng.random_range(0.2..6.0),
        );
        let ground = w
            .height_m(o.x.clamp(0.0, 40.0), o.y.clamp(0.0, 30.0))
            .unwrap_or(0.0);
        let o = DVec3::new(o.x, o.y, o.z + ground.max(0.0) + 0.05);
        let az: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        // A third of the rays are grazing (within 2° of horizontal).
        let el_deg: f64 = if k % 3 == 0 {
            rng.random_range(-2.0..0.5)
        } else {
            rng.random_range(-89.0..10.0)
        };
        let el = el_deg.to_radians();
        // Half the directions are not unit vectors (t is then in units of `d`).
        let scale = if k % 2 == 0 {
            1.0
        } else {
            rng.random_range(0.3..3.0)
        };
        let d = DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin()) * scale;
        let ours = w.raycast(o, d, 200.0).map(|h| h.t);
        let ray = Ray::new(to_parry(&w, o, true), to_parry(&w, d, false));
        let theirs = hf.cast_local_ray(&ray, 200.0, true).map(f64::from);
        let ok = match (ours, theirs) {
            (None, None) => true,
            (Some(a), Some(b)) => (a - b).abs() <= rel_tol * b.max(1.0),
            _ => false,
        };
        if ours.is_some() {
            hits += 1;
        }
        if ok {
            agree += 1;
        }
    }
    assert!(hits > n / 3, "too few hits to be a meaningful test: {hits}");
    agree as f64 / n as f64
}

#[test]
fn raycast_agrees_with_parry_heightfield() {
    // Coarse cells make the diagonal choice matter (centimetres), fine cells
    // are what the presets use.
    for cell_m in [1.0, 0.25] {
        let frac = parry_agreement(cell_m, 1e-4);
        assert!(frac >= 0.999, "cell {cell_m}: only {frac} agree");
    }
}

#[test]
fn rays_leaving_the_world_miss() {
    let w = World::new(hilly_spec()).unwrap();
    // Going down but outside the rectangle.
    assert!(w
        .raycast(
            DVec3::new(-1.0, 5.0, 1.0),
            DVec3::new(-0.1, 0.0, -1.0),
            100.0
        )
        .is_none());
    // Grazing ray that would hit flat ground only beyond the east edge.
    let d = DVec3::new(1.0, 0.0, -0.001);
    assert!(w.raycast(DVec3::new(35.0, 28.0, 1.0), d, 1e4).is_none());
    // Upward ray misses.
    assert!(w
        .raycast(DVec3::new(5.0, 5.0, 1.0), DVec3::new(1.0, 0.0, 0.01), 1e4)
        .is_none());
    // max_t is respected.
    assert!(w
        .raycast(DVec3::new(2.0, 28.0, 1.0), DVec3::new(0.0, 0.0, -1.0), 0.5)
        .is_none());
    let hit = w
        .raycast(DVec3::new(2.0, 28.0, 1.0), DVec3::new(0.0, 0.0, -2.0), 0.6)
        .unwrap();
    assert!((hit.t - 0.5).abs() < 1e-12);
}

#[test]
fn texture_has_bands_that_fade_with_footprint() {
    let w = World::new(WorldSpec::default()).unwrap();
    let stats = |footprint: f64, across_x: bool| {
        let vals: Vec<f64> = (0..4000)
            .map(|k| {
                let s = 5.0 + k as f64 * 0.005;
                if across_x {
                    w.albedo(s, 20.0, footprint)
                } else {
                    w.albedo(20.0, s, footprint)
                }
            })
            .collect();
        let mean = vals.iter().sum::<f64>() / vals.len() as f64;
        let var = vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / vals.len() as f64;
        (mean, var.sqrt())
    };
    let (mean, sd) = stats(0.0, true);
    assert!(
        (mean - 0.75).abs() < 0.05 && sd > 0.06,
        "mean {mean} sd {sd}"
    );
    // Bands run north-south by default: without meander, along y the albedo
    // varies only by the grain.
    let straight = World::new(WorldSpec {
        texture: TextureParams {
            meander_amplitude_m: 0.0,
            ..TextureParams::default()
        },
        ..WorldSpec::default()
    })
    .unwrap();
    let along: Vec<f64> = (0..2000)
        .map(|k| straight.albedo(20.0, 5.0 + k as f64 * 0.01, 0.0))
        .collect();
    let m = along.iter().sum::<f64>() / along.len() as f64;
    let sd_along = (along.iter().map(|v| (v - m).powi(2)).sum::<f64>() / along.len() as f64).sqrt();
    assert!(sd_along < 0.5 * sd, "{sd_along} vs {sd}");
    // The meander moves the bands sideways.
    assert!((0..200).any(|k| (w.albedo(20.0, k as f64 * 0.1, 0.05)
        - straight.albedo(20.0, k as f64 * 0.1, 0.05))
    .abs()
        > 0.05));
    // A 3 m footprint removes the bands.
    let (mean_far, sd_far) = stats(3.0, true);
    assert!(
        sd_far < 0.01 && (mean_far - 0.75).abs() < 0.03,
        "{mean_far} {sd_far}"
    );
    for k in 0..1000 {
        let a = w.albedo(k as f64 * 0.037, k as f64 * 0.011, 0.0);
        assert!((0.0..=1.0).contains(&a));
    }
    // Seeded: same seed, same texture; another seed, another texture.
    let w2 = World::new(WorldSpec::default()).unwrap();
    let w3 = World::new(WorldSpec {
        seed: 99,
        ..WorldSpec::default()
    })
    .unwrap();
    let probe = |w: &World| {
        (0..200)
            .map(|k| w.albedo(k as f64 * 0.1, 3.0, 0.0))
            .collect::<Vec<_>>()
    };
    assert_eq!(probe(&w), probe(&w2));
    assert_ne!(probe(&w), probe(&w3));
}

#[test]
fn backdrop_sky_ridge_and_far_ground() {
    let w = World::new(WorldSpec::default()).unwrap();
    let b = &w.spec().backdrop;
    let zenith = w.backdrop(DVec3::Z);
    assert!((zenith - b.sky_zenith_brightness).abs() < 1e-9);
    // Just above the horizon every direction is ridge (ridge top >= 35% of its height).
    for k in 0..36 {
        let az = k as f64 * 10f64.to_radians();
        let el = 0.2f64.to_radians();
        let d = DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
        assert_eq!(w.backdrop(d), b.ridge_brightness);
    }
    let above = 5f64.to_radians();
    let sky = w.backdrop(DVec3::new(above.cos(), 0.0, above.sin()));
    assert!(sky > 0.85);
    let below = w.backdrop(DVec3::new(1.0, 0.0, -0.01));
    let flat_lit = 0.75 * (0.5 + 0.5 * 30f64.to_radians().sin());
    assert!((below - flat_lit).abs() < 1e-9);
    let cloudy = World::new(WorldSpec {
        backdrop: BackdropParams {
            cloud_amount: 0.5,
            ..BackdropParams::default()
        },
        ..WorldSpec::default()
    })
    .unwrap();
    let n_cloud = (0..400)
        .filter(|k| {
            let az = *k as f64 * 0.05;
            let d = DVec3::new(az.cos(), az.sin(), 0.6);
            cloudy.backdrop(d) > w.backdrop(d) + 0.02
        })
        .count();
    assert!(n_cloud > 40 && n_cloud < 360, "{n_cloud}");
}

#[test]
fn texture_pyramid_matches_the_analytic_filter() {
    let w = World::new(WorldSpec::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (mut sum, mut worst) = (0.0f64, 0.0f64);
    let n = 20_000u32;
    for _ in 0..n {
        let p = DVec2::new(rng.random_range(0.0..40.0), rng.random_range(0.0..40.0));
        let f: f64 = 10f64.powf(rng.random_range(-3.0..0.7));
        let a = w.texture.albedo(p, f, f);
        let b = w.texture.albedo_exact(p, f, f);
        sum += (a - b).abs();
        worst = worst.max((a - b).abs());
    }
    let mean = sum / f64::from(n);
    assert!(mean < 0.01 && worst < 0.08, "mean {mean} worst {worst}");
}

#[test]
fn prepared_origin_casts_the_same() {
    let w = World::new(hilly_spec()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let origins = [
        DVec3::new(2.0, 28.0, 1.2),  // above level snow (fast path)
        DVec3::new(12.0, 10.0, 4.0), // above a hill top
        DVec3::new(-3.0, 12.0, 1.0), // outside the world
        DVec3::new(20.0, 5.0, -0.5), // in the depression
        DVec3::new(f64::NAN, 1.0, 1.0),
    ];
    for o in origins {
        let prepared = w.ray_origin(o);
        for _ in 0..2000 {
            let d = DVec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-0.6..0.1),
            );
            let a = w.raycast(o, d, 80.0).map(|h| (h.t.to_bits(), h.normal));
            let b = w
                .raycast_from(&prepared, d, 80.0)
                .map(|(t, n)| (t.to_bits(), n));
            assert_eq!(a, b, "{o} {d}");
        }
    }
}

#[test]
fn band_wrap_without_division_is_bit_identical() {
    let w = World::new(WorldSpec::default()).unwrap();
    let t = &w.texture;
    let p = t.period_for_test();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut values = vec![
        0.0,
        -0.0,
        p,
        -p,
        2.0 * p,
        -2.0 * p,
        1e-300,
        -1e-300,
        f64::MIN_POSITIVE,
        -f64::MIN_POSITIVE,
        f64::NAN,
        1e12,
        -1e12,
    ];
    // Neighbours of the range ends, a few ulps either side.
    for base in [
        p,
        -p,
        p * (1.0 - 2f64.powi(-50)),
        -p * 2f64.powi(-1000),
        0.0,
    ] {
        let mut x = base;
        let mut y = base;
        for _ in 0..8 {
            x = f64::from_bits(x.to_bits().wrapping_add(1));
            y = f64::from_bits(y.to_bits().wrapping_sub(1));
            values.push(x);
            values.push(y);
        }
    }
    for _ in 0..20_000 {
        values.push(rng.random_range(-3.0 * p..3.0 * p));
        values.push(rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-30..3)));
    }
    for s0 in values {
        assert_eq!(
            t.wrap_s_for_test(s0).to_bits(),
            t.wrap_s_reference(s0).to_bits(),
            "{s0:e}"
        );
    }
}

#[test]
fn second_band_family_is_off_by_default_and_adds_crossing_bands() {
    let straight = TextureParams {
        meander_amplitude_m: 0.0,
        grain_amplitude: 0.0,
        ..TextureParams::default()
    };
    let one = World::new(WorldSpec {
        texture: straight.clone(),
        ..WorldSpec::default()
    })
    .unwrap();
    // The default leaves the second family out entirely.
    let plain = World::new(WorldSpec::default()).unwrap();
    assert_eq!(
        WorldSpec::default().texture.second_stripe_direction_deg,
        None
    );
    let zero = TextureParams {
        second_stripe_direction_deg: None,
        second_stripe_contrast: 0.9,
        ..TextureParams::default()
    };
    let same = World::new(WorldSpec {
        texture: zero,
        ..WorldSpec::default()
    })
    .unwrap();
    let dp = (DVec2::new(0.01, 0.0), DVec2::new(0.0, 0.02));
    for k in 0..500 {
        let (x, y) = (3.0 + k as f64 * 0.037, 7.0 + k as f64 * 0.011);
        assert_eq!(
            plain.albedo_aniso(x, y, dp.0, dp.1).to_bits(),
            same.albedo_aniso(x, y, dp.0, dp.1).to_bits()
        );
    }
    // A second family at 45°: along y the first family is constant, the
    // second is not.
    let two = World::new(WorldSpec {
        texture: TextureParams {
            second_stripe_direction_deg: Some(135.0),
            ..straight
        },
        ..WorldSpec::default()
    })
    .unwrap();
    let sd_along_y = |w: &World| {
        let v: Vec<f64> = (0..2000)
            .map(|k| w.albedo(20.0, 5.0 + k as f64 * 0.01, 0.0))
            .collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|a| (a - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
    };
    let (s1, s2) = (sd_along_y(&one), sd_along_y(&two));
    assert!(s1 < 1e-9 && s2 > 0.05, "one family {s1}, two {s2}");
    // The batch version agrees with the single one, bit for bit, over
    // more than one batch and for footprints from fine to coarse, with one
    // family and with two.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let n = 100;
    let p: Vec<DVec2> = (0..n)
        .map(|_| DVec2::new(rng.random_range(-5.0..45.0), rng.random_range(-5.0..45.0)))
        .collect();
    let scale = |k: usize| 10f64.powf(-3.0 + 4.0 * k as f64 / n as f64);
    let du: Vec<DVec2> = (0..n).map(|k| dp.0 * scale(k)).collect();
    let dv: Vec<DVec2> = (0..n).map(|k| dp.1 * scale(n - 1 - k)).collect();
    for w in [&one, &two] {
        let mut batch = vec![0.0; n];
        w.albedo_aniso_batch(&p, &du, &dv, &mut batch);
        for k in 0..n {
            assert_eq!(
                batch[k].to_bits(),
                w.albedo_aniso(p[k].x, p[k].y, du[k], dv[k]).to_bits(),
                "point {k}"
            );
        }
    }
    // Bad values are rejected with the key's name.
    let bad = World::new(WorldSpec {
        texture: TextureParams {
            second_stripe_contrast: 1.5,
            ..TextureParams::default()
        },
        ..WorldSpec::default()
    });
    let msg = match bad {
        Err(e) => e.to_string(),
        Ok(_) => panic!("a contrast of 1.5 was accepted"),
    };
    assert!(msg.contains("second_stripe_contrast"), "{msg}");
}

/// Columns of rays cast bottom-up with the bound of the ray below
/// (`raycast_coherent`) find exactly the hits of independent casts, and the
/// bound never passes the true hit: upright and rolled columns (where the
/// bound holds only as far as the steepest facet allows), origins above
/// level snow, hill tops and slopes, near the edges, and outside the world
/// (no bound there).
#[test]
fn coherent_columns_cast_the_same() {
    let w = World::new(hilly_spec()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let origins = [
        DVec3::new(2.0, 28.0, 1.2),
        DVec3::new(12.0, 10.0, 4.0),
        DVec3::new(9.0, 9.0, 2.6),
        DVec3::new(39.5, 0.5, 1.0),
        DVec3::new(20.0, 5.0, 0.2),
        DVec3::new(-3.0, 12.0, 1.0),
    ];
    let (mut rays, mut bounded, mut hits) = (0usize, 0usize, 0usize);
    for o in origins {
        let prepared = w.ray_origin(o);
        for _ in 0..60 {
            let yaw: f64 = rng.random_range(-3.2..3.2);
            let roll: f64 = rng.random_range(-0.6..0.6);
            let fwd = DVec3::new(yaw.cos(), yaw.sin(), 0.0);
            let right = DVec3::new(yaw.sin(), -yaw.cos(), 0.0);
            // Camera "up" per pixel row, tilted sideways by the roll.
            let up = (DVec3::Z * roll.cos() + right * roll.sin()) / 400.0;
            let u_off: f64 = rng.random_range(-0.5..0.5);
            let mut below: Option<(DVec3, f64)> = None;
            // From 25° below the horizon up to 5° above, bottom first.
            let mut d = fwd + right * u_off - DVec3::Z * 0.47;
            for _ in 0..240 {
                let want = w
                    .raycast_from(&prepared, d, 80.0)
                    .map(|(t, n)| (t.to_bits(), n));
                if let Some((b, c)) = below {
                    let start = w.coherent_start(&prepared, d, b, c);
                    if start > 0.0 {
                        bounded += 1;
                    }
                    if let Some((t, _)) = want {
                        assert!(
                            start <= f64::from_bits(t),
                            "{o} {d}: bound {start} past hit"
                        );
                    }
                }
                let got = w.raycast_coherent(&prepared, d, || below, 80.0);
                let clear = match got {
                    Ok((t, _)) => t,
                    Err(c) => c,
                };
                assert_eq!(got.ok().map(|(t, n)| (t.to_bits(), n)), want, "{o} {d}");
                rays += 1;
                hits += usize::from(want.is_some());
                below = Some((d, clear));
                d += up;
            }
        }
    }
    eprintln!("{rays} rays, {bounded} with a bound, {hits} hits");
    assert!(rays == 6 * 60 * 240 && bounded > rays / 3 && hits > rays / 3);
}

/// The texture turns with its bands: a world whose bands run at `90° + δ`
/// shows at `R(δ)·p` (a turn about the world origin, where the band
/// coordinate and the grain lattice have theirs) what the world with bands
/// at 90° shows at `p`, grain included, for turns up to the grain
/// lattice's 45° fold on either side (beyond it the lattice comes back
/// turned by 90°: another draw of the same noise). The meander is off: its
/// table's grid would differ between the two worlds.
#[test]
fn texture_turns_with_its_bands() {
    let spec = |deg: f64| WorldSpec {
        size_m: [200.0, 200.0],
        cell_m: 1.0,
        texture: TextureParams {
            stripe_direction_deg: deg,
            meander_amplitude_m: 0.0,
            ..TextureParams::default()
        },
        ..WorldSpec::default()
    };
    let base = World::new(spec(90.0)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut checked = 0;
    for delta_deg in [-44.0, -17.0, 23.0, 45.0] {
        let turned = World::new(spec(90.0 + delta_deg)).unwrap();
        let (s, c) = f64::to_radians(delta_deg).sin_cos();
        let mut worst = 0.0f64;
        for _ in 0..2000 {
            let p = DVec2::new(rng.random_range(0.0..100.0), rng.random_range(0.0..100.0));
            let q = DVec2::new(c * p.x - s * p.y, s * p.x + c * p.y);
            // Fine footprints: the grain at full strength.
            let f = rng.random_range(0.0005..0.01);
            let a = base.texture.albedo(p, f, f);
            let b = turned.texture.albedo(q, f, f);
            worst = worst.max((a - b).abs());
            checked += 1;
        }
        assert!(
            worst < 1e-9,
            "turn {delta_deg} deg: worst albedo difference {worst}"
        );
    }
    assert_eq!(checked, 8000);
}

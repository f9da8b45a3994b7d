//! Snow tracks: pairs of dark ruts that vehicles press into the snow, as a
//! factor on the snow albedo.
//!
//! Input: track polylines in the world frame (ENU metres) with a rut width,
//! a gauge (centre-to-centre distance of the two ruts) and a darkness; a
//! query point `(x, y)` and the pixel footprint on the ground (metres).
//! Output: an albedo factor in `[1 − darkness, 1]` (1 off the ruts).
//!
//! Model. A track's centreline is the polyline; its ruts are the two curves
//! at lateral distance `gauge/2` either side. Each segment covers the strip
//! between its two end cuts: square at the track's ends, along the bisector
//! of the two directions at a joint (a mitre join, so a straight track split
//! into segments is the same as one segment, and the outer side of a bend
//! has no gap). At a turn sharper than 90°, or one whose mitre would reach
//! past either segment's end across the strip, both segments end square
//! (the strips overlap on the inside; the outside of the bend has a wedge
//! gap). For a point in a segment's strip at perpendicular distance
//! `d` from its line the rut coordinate is `x = d − gauge/2` and the rut
//! cover is a box `|x| ≤ width/2` filtered by the footprint:
//! `S((x + w/2)/r) − S((x − w/2)/r)` with `S` a smoothstep ramp over
//! `[−1, 1]` and `r = max(footprint/2, 1 mm)` (capped at 2 m). The
//! difference of two equal ramps integrates to the box's width for any `r`,
//! so a rut seen from far fades to its mean instead of aliasing. Where
//! tracks overlap (a joint, a crossing) the largest cover counts. The
//! factor is `1 − darkness · cover`.
//!
//! Segments are binned in a uniform grid of [`BIN_M`] cells over a
//! rectangle fixed at construction (the world's extent); a query looks at
//! one bin. Tracks can grow point by point ([`Tracks::begin`],
//! [`Tracks::push_point`]): a rover leaving its own tracks during a run.
//!
//! Deliberately not done: no rut depth (the heightfield is untouched), no
//! tread pattern, no snow thrown aside, no fading with age.

use glam::DVec2;

/// Edge of a bin of the segment grid, metres.
pub const BIN_M: f64 = 2.0;

/// Largest footprint ramp considered, metres (farther detail is sub-pixel).
const MAX_RAMP_M: f64 = 2.0;

/// One vehicle track (world file table `[[tracks]]`).
#[derive(Clone, Debug, PartialEq)]
pub struct TrackSpec {
    /// Centreline vertices `[x, y]`, metres, world frame; at least two.
    pub points_m: Vec<[f64; 2]>,
    /// Width of each rut, metres, > 0.
    pub width_m: f64,
    /// Distance between the centres of the two ruts, metres, ≥ 0.
    pub gauge_m: f64,
    /// Albedo reduction inside a rut, `[0, 1]`: the albedo there is
    /// `(1 − darkness)` times the snow's.
    pub darkness: f64,
}

/// Invalid track.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackError {
    /// A value is not finite or out of range; `field` names it.
    #[error("{field} = {value} is invalid: {reason}")]
    Invalid {
        /// The key, e.g. `tracks[1].width_m`.
        field: String,
        /// The offending value.
        value: f64,
        /// What is allowed.
        reason: &'static str,
    },
    /// A track needs two points.
    #[error("tracks[{index}].points_m has {count} points; a track needs at least 2")]
    TooFewPoints {
        /// Index of the track.
        index: usize,
        /// Points given.
        count: usize,
    },
    /// Every point of the track is the same: it has no length to draw.
    #[error(
        "tracks[{index}].points_m: every point is the same; a track needs two different points"
    )]
    NoLength {
        /// Index of the track.
        index: usize,
    },
}

/// Largest size of a track point's coordinate, metres (far beyond any
/// world; coordinates larger still lose the rut's width to rounding).
pub const MAX_TRACK_COORD_M: f64 = 1e7;

/// Handle of a track that can grow ([`Tracks::begin`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TrackId(usize);

#[derive(Clone, Debug)]
struct Segment {
    a: DVec2,
    b: DVec2,
    dir: DVec2,
    /// The strip is `(p − a)·n_start ≥ 0` and `(p − b)·n_end ≤ 0`.
    n_start: DVec2,
    n_end: DVec2,
    track: usize,
}

#[derive(Clone, Debug)]
struct Track {
    half_width_m: f64,
    half_gauge_m: f64,
    darkness: f64,
    last: Option<DVec2>,
    last_segment: Option<usize>,
}

/// A set of tracks with a spatial index, queried by the renderer.
#[derive(Clone, Debug, Default)]
pub struct Tracks {
    tracks: Vec<Track>,
    segments: Vec<Segment>,
    nx: usize,
    ny: usize,
    bins: Vec<Vec<u32>>,
}

#[inline]
fn ramp(z: f64) -> f64 {
    let t = (0.5 * (z + 1.0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn check(field: String, value: f64, ok: bool, reason: &'static str) -> Result<(), TrackError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(TrackError::Invalid {
            field,
            value,
            reason,
        })
    }
}

impl Tracks {
    /// An empty set indexing the rectangle `[0, extent_m[0]] × [0, extent_m[1]]`
    /// (points outside it are never darkened).
    pub fn new(extent_m: [f64; 2]) -> Tracks {
        let n = |e: f64| ((e.max(0.0) / BIN_M).ceil() as usize).clamp(1, 1 << 14);
        let (nx, ny) = (n(extent_m[0]), n(extent_m[1]));
        Tracks {
            tracks: Vec::new(),
            segments: Vec::new(),
            nx,
            ny,
            bins: vec![Vec::new(); nx * ny],
        }
    }

    /// A set holding `specs` (validated; errors name `tracks[i].key`).
    pub fn from_specs(extent_m: [f64; 2], specs: &[TrackSpec]) -> Result<Tracks, TrackError> {
        let mut t = Tracks::new(extent_m);
        for (i, s) in specs.iter().enumerate() {
            if s.points_m.len() < 2 {
                return Err(TrackError::TooFewPoints {
                    index: i,
                    count: s.points_m.len(),
                });
            }
            for (k, p) in s.points_m.iter().enumerate() {
                for (c, &v) in p.iter().enumerate() {
                    check(
                        format!("tracks[{i}].points_m[{k}][{c}]"),
                        v,
                        v.abs() <= MAX_TRACK_COORD_M,
                        "must be finite and at most 1e7 m in size",
                    )?;
                }
            }
            if s.points_m.iter().all(|p| *p == s.points_m[0]) {
                return Err(TrackError::NoLength { index: i });
            }
            let id = t.begin_checked(i, s.width_m, s.gauge_m, s.darkness)?;
            for p in &s.points_m {
                t.push_point(id, DVec2::from(*p));
            }
        }
        Ok(t)
    }

    fn begin_checked(
        &mut self,
        i: usize,
        width_m: f64,
        gauge_m: f64,
        darkness: f64,
    ) -> Result<TrackId, TrackError> {
        check(
            format!("tracks[{i}].width_m"),
            width_m,
            width_m > 0.0 && width_m <= 100.0,
            "must be in (0, 100]",
        )?;
        check(
            format!("tracks[{i}].gauge_m"),
            gauge_m,
            (0.0..=100.0).contains(&gauge_m),
            "must be in [0, 100]",
        )?;
        check(
            format!("tracks[{i}].darkness"),
            darkness,
            (0.0..=1.0).contains(&darkness),
            "must be in [0, 1]",
        )?;
        self.tracks.push(Track {
            half_width_m: 0.5 * width_m,
            half_gauge_m: 0.5 * gauge_m,
            darkness,
            last: None,
            last_segment: None,
        });
        Ok(TrackId(self.tracks.len() - 1))
    }

    /// Starts a new, empty track (rut width, gauge, darkness as in
    /// [`TrackSpec`]); errors name `tracks[k]` with `k` its index here.
    pub fn begin(
        &mut self,
        width_m: f64,
        gauge_m: f64,
        darkness: f64,
    ) -> Result<TrackId, TrackError> {
        let i = self.tracks.len();
        self.begin_checked(i, width_m, gauge_m, darkness)
    }

    /// Appends a centreline point to track `id` (a point equal to the last
    /// one, or not finite, is ignored).
    pub fn push_point(&mut self, id: TrackId, p: DVec2) {
        if !p.is_finite() {
            return;
        }
        let track = &mut self.tracks[id.0];
        let Some(a) = track.last else {
            track.last = Some(p);
            return;
        };
        let d = p - a;
        let len = d.length();
        if len <= 0.0 {
            return;
        }
        let reach = track.half_gauge_m + track.half_width_m + MAX_RAMP_M;
        let prev = track.last_segment;
        track.last = Some(p);
        track.last_segment = Some(self.segments.len());
        let dir = d / len;
        let mut n_start = dir;
        if let Some(k) = prev {
            // Mitre: both segments end on the bisector of their directions,
            // where the bisector crosses the ruts within both segments: a
            // turn of θ moves the cut by `strip · tan(θ/2)` along the strip
            // at the outer rut's edge. A sharper turn (a hairpin, where
            // the bisector runs nearly along the segments and would cut
            // away a side of each) ends both segments square instead.
            let prev_seg = &self.segments[k];
            let cos_turn = prev_seg.dir.dot(dir);
            let m = prev_seg.dir + dir;
            let shorter = (prev_seg.b - prev_seg.a).length().min(len);
            // tan(θ/2) = sin θ / (1 + cos θ).
            let tan_half = prev_seg.dir.perp_dot(dir).abs() / (1.0 + cos_turn);
            let strip = track.half_gauge_m + track.half_width_m;
            if cos_turn >= 0.0 && m.length() > 1e-9 && strip * tan_half <= shorter {
                let m = m.normalize();
                self.segments[k].n_end = m;
                n_start = m;
            }
        }
        let seg = Segment {
            a,
            b: p,
            dir,
            n_start,
            n_end: dir,
            track: id.0,
        };
        let idx = self.segments.len() as u32;
        self.segments.push(seg);
        let lo = a.min(p) - DVec2::splat(reach);
        let hi = a.max(p) + DVec2::splat(reach);
        let bx = |x: f64, n: usize| ((x / BIN_M).floor().max(0.0) as usize).min(n - 1);
        if hi.x < 0.0 || hi.y < 0.0 {
            return;
        }
        let (x0, x1) = (bx(lo.x, self.nx), bx(hi.x, self.nx));
        let (y0, y1) = (bx(lo.y, self.ny), bx(hi.y, self.ny));
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                // Only bins the segment's reach actually touches: distance
                // from the bin centre to the segment below reach + half a
                // bin diagonal.
                let c = DVec2::new((ix as f64 + 0.5) * BIN_M, (iy as f64 + 0.5) * BIN_M);
                let t = (c - a).dot(d / len).clamp(0.0, len);
                let dist = (c - (a + d / len * t)).length();
                if dist <= reach + BIN_M * std::f64::consts::FRAC_1_SQRT_2 {
                    self.bins[iy * self.nx + ix].push(idx);
                }
            }
        }
    }

    /// Whether there are no track segments at all.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.segments.is_empty()
    }

    /// Number of tracks.
    pub fn track_count(&self) -> usize {
        self.tracks.len()
    }

    /// Number of centreline segments.
    pub fn segment_count(&self) -> usize {
        self.segments.len()
    }

    /// Albedo factor at `p` (metres, world frame) for a pixel footprint of
    /// `footprint_m` on the ground: `1 − darkness · cover`, see the module
    /// docs; 1 off every rut and outside the indexed rectangle.
    #[inline]
    pub fn albedo_factor(&self, p: DVec2, footprint_m: f64) -> f64 {
        if self.segments.is_empty() || !(p.x >= 0.0 && p.y >= 0.0) {
            return 1.0;
        }
        let (ix, iy) = ((p.x / BIN_M) as usize, (p.y / BIN_M) as usize);
        if ix >= self.nx || iy >= self.ny {
            return 1.0;
        }
        let r = (0.5 * footprint_m).clamp(1e-3, MAX_RAMP_M);
        let inv_r = 1.0 / r;
        let mut dark = 0.0f64;
        for &k in &self.bins[iy * self.nx + ix] {
            let s = &self.segments[k as usize];
            if (p - s.a).dot(s.n_start) < 0.0 || (p - s.b).dot(s.n_end) > 0.0 {
                continue;
            }
            let tr = &self.tracks[s.track];
            let d = s.dir.perp_dot(p - s.a).abs();
            let hw = tr.half_width_m;
            // The near rut at `d − gauge/2`, the far one at `d + gauge/2`
            // (it matters once the footprint is wider than the gap).
            let box_cover = |x: f64| {
                if x.abs() >= hw + r {
                    0.0
                } else {
                    ramp((x + hw) * inv_r) - ramp((x - hw) * inv_r)
                }
            };
            let cover = box_cover(d - tr.half_gauge_m) + box_cover(d + tr.half_gauge_m);
            dark = dark.max(tr.darkness * cover.min(1.0));
        }
        1.0 - dark
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one() -> Tracks {
        Tracks::from_specs(
            [20.0, 20.0],
            &[TrackSpec {
                points_m: vec![[2.0, 10.0], [18.0, 10.0]],
                width_m: 0.3,
                gauge_m: 1.2,
                darkness: 0.4,
            }],
        )
        .unwrap()
    }

    /// A hairpin turn renders as its two legs do as separate tracks (the
    /// mitre of a near reversal ran along the legs and cut away their
    /// inner ruts), and a gentle bend as its straight parts with no gap.
    #[test]
    fn a_hairpin_is_its_two_legs() {
        let spec = |points_m: Vec<[f64; 2]>| TrackSpec {
            points_m,
            width_m: 0.3,
            gauge_m: 1.2,
            darkness: 0.8,
        };
        let (a, b, c) = ([5.0, 10.0], [15.0, 10.5], [5.0, 11.0]);
        let hairpin = Tracks::from_specs([20.0, 20.0], &[spec(vec![a, b, c])]).unwrap();
        let legs = Tracks::from_specs([20.0, 20.0], &[spec(vec![a, b]), spec(vec![b, c])]).unwrap();
        let mut dark = 0;
        for i in 0..400 {
            for j in 0..100 {
                let p = DVec2::new(3.0 + 0.04 * f64::from(i), 8.0 + 0.05 * f64::from(j));
                let (h, l) = (hairpin.albedo_factor(p, 0.01), legs.albedo_factor(p, 0.01));
                assert_eq!(h, l, "at {p}");
                dark += usize::from(h < 0.5);
            }
        }
        assert!(dark > 1000, "only {dark} dark samples");
        // A 20° bend: the rut continues across the joint on both sides.
        let bend = Tracks::from_specs(
            [20.0, 20.0],
            &[spec(vec![[2.0, 10.0], [10.0, 10.0], [17.0, 12.55]])],
        )
        .unwrap();
        for side in [-0.6, 0.6] {
            let at_joint = bend.albedo_factor(DVec2::new(10.0, 10.0 + side), 0.01);
            assert!(at_joint < 0.5, "side {side}: {at_joint}");
        }
    }

    #[test]
    fn two_ruts_at_the_gauge() {
        let t = one();
        let f = |y: f64| t.albedo_factor(DVec2::new(10.0, y), 0.001);
        assert!((f(10.6) - 0.6).abs() < 1e-9 && (f(9.4) - 0.6).abs() < 1e-9);
        assert_eq!(f(10.0), 1.0); // between the ruts
        assert_eq!(f(10.9), 1.0); // outside
        assert!((f(10.6 + 0.149) - 0.6).abs() < 1e-9);
        // Square cut at the ends; off the indexed rectangle: untouched.
        assert_eq!(t.albedo_factor(DVec2::new(1.9, 10.6), 0.001), 1.0);
        assert_eq!(t.albedo_factor(DVec2::new(-1.0, 10.6), 0.001), 1.0);
    }

    #[test]
    fn filtering_keeps_the_mean_darkness() {
        let t = one();
        for footprint in [0.001, 0.1, 0.5, 2.0] {
            // Mean of (1 - factor) across the track = 2 ruts · width · darkness / span.
            let n = 40_000;
            let (lo, hi) = (7.0, 13.0);
            let sum: f64 = (0..n)
                .map(|k| {
                    let y = lo + (hi - lo) * (k as f64 + 0.5) / n as f64;
                    1.0 - t.albedo_factor(DVec2::new(10.0, y), footprint)
                })
                .sum::<f64>()
                * (hi - lo)
                / n as f64;
            assert!((sum - 2.0 * 0.3 * 0.4).abs() < 2e-3, "{footprint}: {sum}");
        }
    }

    #[test]
    fn growing_track_matches_a_given_one_and_joins_are_mitred() {
        let mut g = Tracks::new([20.0, 20.0]);
        let id = g.begin(0.3, 1.2, 0.4).unwrap();
        for x in [2.0, 6.0, 10.0, 14.0, 18.0] {
            g.push_point(id, DVec2::new(x, 10.0));
        }
        let t = one();
        for k in 0..2000 {
            let p = DVec2::new(2.0 + 0.008 * k as f64, 9.0 + 0.001 * k as f64);
            assert!((g.albedo_factor(p, 0.05) - t.albedo_factor(p, 0.05)).abs() < 1e-12);
        }
        // An L-shaped track: the outer rut turns a square corner, the
        // inner one too, and the ground between them stays untouched.
        let mut l = Tracks::new([20.0, 20.0]);
        let id = l.begin(0.3, 1.2, 0.4).unwrap();
        for p in [[2.0, 10.0], [10.0, 10.0], [10.0, 18.0]] {
            l.push_point(id, DVec2::from(p));
        }
        let f = |x: f64, y: f64| l.albedo_factor(DVec2::new(x, y), 0.001);
        assert!((f(10.6, 9.4) - 0.6).abs() < 1e-9);
        assert!((f(9.4, 10.6) - 0.6).abs() < 1e-9);
        assert!((f(10.6, 12.0) - 0.6).abs() < 1e-9 && (f(8.0, 9.4) - 0.6).abs() < 1e-9);
        assert_eq!(f(10.0, 10.0), 1.0);
        assert_eq!(f(10.3, 9.7), 1.0);
    }

    #[test]
    fn bad_values_are_named() {
        let bad = |s: TrackSpec| {
            Tracks::from_specs([10.0, 10.0], &[s])
                .unwrap_err()
                .to_string()
        };
        let good = TrackSpec {
            points_m: vec![[1.0, 1.0], [5.0, 5.0]],
            width_m: 0.3,
            gauge_m: 1.2,
            darkness: 0.4,
        };
        let e = bad(TrackSpec {
            width_m: 0.0,
            ..good.clone()
        });
        assert!(e.contains("tracks[0].width_m"), "{e}");
        let e = bad(TrackSpec {
            darkness: 1.5,
            ..good.clone()
        });
        assert!(e.contains("tracks[0].darkness"), "{e}");
        let e = bad(TrackSpec {
            gauge_m: f64::NAN,
            ..good.clone()
        });
        assert!(e.contains("tracks[0].gauge_m"), "{e}");
        let e = bad(TrackSpec {
            points_m: vec![[1.0, 1.0]],
            ..good.clone()
        });
        assert!(e.contains("at least 2"), "{e}");
        let e = bad(TrackSpec {
            points_m: vec![[1.0, 1.0], [f64::INFINITY, 2.0]],
            ..good.clone()
        });
        assert!(e.contains("tracks[0].points_m[1][0]"), "{e}");
        let e = bad(TrackSpec {
            points_m: vec![[1.0, 1.0], [2.0, 1e20]],
            ..good.clone()
        });
        assert!(e.contains("tracks[0].points_m[1][1]"), "{e}");
        let e = bad(TrackSpec {
            points_m: vec![[3.0, 1.0]; 3],
            ..good
        });
        assert!(e.contains("every point is the same"), "{e}");
    }
}

//! QFT templates: the plant set at one frequency on the Nichols chart (phase in degrees, gain
//! in dB), with its convex hull and a non-convex boundary.
//!
//! A template comes from any list of plants: the Cartesian grid of [`crate::plant::grid`]
//! (any density; 3 points per parameter is the paper's 3^10 set), the vertices of the
//! uncertainty box ([`crate::plant::vertices`]) or points along its edges ([`crate::plant::edges`]).
//!
//! ## Which outline the bounds use
//! The paper bounded its templates by their convex hull, which is conservative where a
//! template is not convex. Ours use the non-convex boundary instead: the bound computation only
//! needs the points on the outline of the template, because every spec of [`crate::qft::bounds`] is
//! either the spread of `log |T|` (a harmonic function of `L` away from `L = 0` and `L = -1`, so
//! its extremes over a region lie on the region's boundary) or a disc that the template must
//! not enter. [`Template::outline`] is that point set: the highest and lowest point of each of
//! [`BINS`] phase strips, the leftmost and rightmost point of each of [`BINS`] gain strips, and
//! the convex hull's vertices (extreme points lie on every outline). [`Template::boundary`] is
//! the closed polygon of the phase-strip extremes and [`Template::hull`] the convex hull; their
//! areas ([`polygon_area`]) show how much the hull would add.

use num_complex::Complex64;
use rayon::prelude::*;
use serde::Serialize;

use crate::plant::{Plant, UncertaintyBox, vertices};

/// A point on the Nichols chart, `(phase deg, gain dB)`.
pub type Point = (f64, f64);

/// A coordinate of a point (phase, gain, or a combination).
type Coordinate = fn(&Point) -> f64;

/// Phase strips and gain strips of the non-convex boundary.
pub const BINS: usize = 64;

/// The plant set at one frequency. Points are `(phase deg, gain dB)`; phases are unwrapped to
/// lie within 180 degrees of the nominal plant's phase, which is in (-360, 0].
#[derive(Debug, Clone, Serialize)]
pub struct Template {
    /// Frequency in rad/s.
    pub w: f64,
    /// The nominal plant.
    pub nominal: (f64, f64),
    /// Every plant of the set.
    pub points: Vec<(f64, f64)>,
    /// Convex hull, counter-clockwise, no repeated first vertex.
    pub hull: Vec<(f64, f64)>,
    /// Non-convex boundary: the highest point of each phase strip left to right, then the lowest
    /// right to left.
    pub boundary: Vec<(f64, f64)>,
    /// The points the bounds are computed from (see the module docs).
    pub outline: Vec<(f64, f64)>,
}

impl Template {
    /// The template of `plants` at `w` rad/s around the nominal plant `nominal`.
    pub fn new(plants: &[Plant], nominal: &Plant, w: f64) -> Template {
        let (p0, g0) = nominal.nichols(w);
        let points: Vec<Point> = plants
            .iter()
            .map(|p| {
                let (phase, gain) = p.nichols(w);
                (p0 + wrap180(phase - p0), gain)
            })
            .collect();
        let hull = convex_hull(&points);
        let boundary = phase_envelope(&points);
        let mut outline = boundary.clone();
        outline.extend(gain_envelope(&points));
        outline.extend(hull.iter().copied());
        outline.sort_by(|a, b| a.partial_cmp(b).expect("finite template points"));
        outline.dedup();
        Template { w, nominal: (p0, g0), points, hull, boundary, outline }
    }

    /// Templates at each frequency, computed in parallel.
    pub fn at(plants: &[Plant], nominal: &Plant, freqs: &[f64]) -> Vec<Template> {
        freqs.par_iter().map(|&w| Template::new(plants, nominal, w)).collect()
    }

    /// `(min, max)` of the phases and of the gains: `((phase_min, phase_max), (gain_min, gain_max))`.
    pub fn extents(&self) -> ((f64, f64), (f64, f64)) {
        let fold = |f: fn(&(f64, f64)) -> f64| {
            self.points.iter().map(f).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)))
        };
        (fold(|p| p.0), fold(|p| p.1))
    }

    /// The outline as offsets from the nominal plant: `G_p(jw)/G_0(jw)` as (phase deg, gain dB).
    pub fn outline_offsets(&self) -> Vec<(f64, f64)> {
        self.offsets(&self.outline)
    }

    /// The boundary polygon as offsets from the nominal plant.
    pub fn boundary_offsets(&self) -> Vec<(f64, f64)> {
        self.offsets(&self.boundary)
    }

    fn offsets(&self, points: &[(f64, f64)]) -> Vec<(f64, f64)> {
        points.iter().map(|&(p, g)| (p - self.nominal.0, g - self.nominal.1)).collect()
    }
}

/// `x` wrapped into (-180, 180].
pub fn wrap180(x: f64) -> f64 {
    let y = x.rem_euclid(360.0);
    if y > 180.0 { y - 360.0 } else { y }
}

/// The convex hull by Andrew's monotone chain, counter-clockwise. Points strictly inside the
/// octagon of the eight extreme points (least and greatest `x`, `y`, `x + y`, `x - y`) cannot be
/// vertices and are dropped first (Akl-Toussaint), which leaves a few percent of a template.
pub fn convex_hull(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut pts = akl_toussaint(points);
    pts.sort_by(|a, b| a.partial_cmp(b).expect("finite template points"));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> =
            if pass == 0 { Box::new(pts.iter()) } else { Box::new(pts.iter().rev()) };
        for &p in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// The points not strictly inside the octagon of the extreme points.
fn akl_toussaint(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let keys = |p: &Point| [p.0, p.1, p.0 + p.1, p.0 - p.1];
    // One pass for the four keys' least (the first on ties) and greatest (the last on ties).
    let Some(&first) = points.first() else { return Vec::new() };
    let at_first = keys(&first);
    let mut least: [(f64, Point); 4] = std::array::from_fn(|j| (at_first[j], first));
    let mut greatest = least;
    for p in &points[1..] {
        for (j, k) in keys(p).into_iter().enumerate() {
            if k.total_cmp(&least[j].0).is_lt() {
                least[j] = (k, *p);
            }
            if k.total_cmp(&greatest[j].0).is_ge() {
                greatest[j] = (k, *p);
            }
        }
    }
    let mut octagon: Vec<Point> = least.iter().zip(&greatest).flat_map(|(lo, hi)| [lo.1, hi.1]).collect();
    // Order the octagon's vertices by angle about their centroid (counter-clockwise).
    let n = octagon.len().max(1) as f64;
    let c = octagon.iter().fold((0.0, 0.0), |acc, p| (acc.0 + p.0 / n, acc.1 + p.1 / n));
    octagon.sort_by(|a, b| (a.1 - c.1).atan2(a.0 - c.0).total_cmp(&(b.1 - c.1).atan2(b.0 - c.0)));
    octagon.dedup();
    let m = octagon.len();
    if m < 3 {
        return points.to_vec();
    }
    let strictly_inside = |p: &(f64, f64)| {
        (0..m).all(|i| {
            let (a, b) = (octagon[i], octagon[(i + 1) % m]);
            (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0) > 0.0
        })
    };
    points.iter().filter(|p| !strictly_inside(p)).copied().collect()
}

/// Area of a simple polygon (shoelace formula), in deg dB.
pub fn polygon_area(poly: &[(f64, f64)]) -> f64 {
    let n = poly.len();
    (0..n).map(|i| poly[i].0 * poly[(i + 1) % n].1 - poly[(i + 1) % n].0 * poly[i].1).sum::<f64>().abs() / 2.0
}

/// Index of the strip of `x` among [`BINS`] strips over `[lo, hi]`.
fn strip(x: f64, lo: f64, hi: f64) -> usize {
    if hi <= lo { 0 } else { (((x - lo) / (hi - lo)) * BINS as f64).floor().clamp(0.0, (BINS - 1) as f64) as usize }
}

/// For each of [`BINS`] strips along coordinate `along`, the points with the least and the
/// greatest other coordinate: `(lowest per strip, highest per strip)`, strips in order.
fn strip_extremes(points: &[Point], along: Coordinate, across: Coordinate) -> (Vec<Point>, Vec<Point>) {
    let (lo, hi) = points.iter().map(along).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    let mut low: Vec<Option<(f64, f64)>> = vec![None; BINS];
    let mut high: Vec<Option<(f64, f64)>> = vec![None; BINS];
    for p in points {
        let k = strip(along(p), lo, hi);
        if low[k].is_none_or(|q| across(p) < across(&q)) {
            low[k] = Some(*p);
        }
        if high[k].is_none_or(|q| across(p) > across(&q)) {
            high[k] = Some(*p);
        }
    }
    (low.into_iter().flatten().collect(), high.into_iter().flatten().collect())
}

/// The non-convex boundary polygon: top of each phase strip left to right, bottom right to left.
fn phase_envelope(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let (bottom, top) = strip_extremes(points, |p| p.0, |p| p.1);
    let mut polygon = top;
    polygon.extend(bottom.into_iter().rev());
    polygon.dedup();
    polygon
}

/// The lowest and highest gain at which the closed polygon `poly` crosses phase `x`: the
/// vertical extent of the filled template there; `None` outside its phase range.
pub fn vertical_extent(poly: &[(f64, f64)], x: f64) -> Option<(f64, f64)> {
    let n = poly.len();
    let crossings = (0..n).filter_map(|i| {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let (lo, hi) = if a.0 <= b.0 { (a, b) } else { (b, a) };
        if x < lo.0 || x > hi.0 {
            return None;
        }
        Some(if hi.0 == lo.0 { lo.1.min(hi.1) } else { lo.1 + (x - lo.0) / (hi.0 - lo.0) * (hi.1 - lo.1) })
    });
    let (min, max) = crossings.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
    (min <= max).then_some((min, max))
}

/// The leftmost and rightmost point of each gain strip.
fn gain_envelope(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let (left, right) = strip_extremes(points, |p| p.1, |p| p.0);
    left.into_iter().chain(right).collect()
}

/// The spread of the high-frequency gain `ksp Ks ke (Ai + Ao) / (tau C ma)` over the
/// uncertainty box, in dB: as `w -> inf`, `G(jw) -> that / w^4` for every plant, so the
/// template shrinks to a vertical segment of this length (the paper's `V_inf`).
/// Returns `(min, max)` of the gain in dB relative to the nominal plant's.
pub fn high_frequency_spread(uncertainty: &UncertaintyBox) -> (f64, f64) {
    let hf = |p: &Plant| {
        let g = p.tf();
        // With den = tau C ma s^4 + ..., num/den * s^4 -> num / (leading coefficient of den).
        g.num.leading() / g.den.leading()
    };
    let nominal = hf(&uncertainty.nominal());
    // Each factor is monotone in its parameter, so the extremes are at vertices of the box.
    vertices(uncertainty)
        .iter()
        .map(|p| crate::lti::tf::db(hf(p) / nominal))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)))
}

/// `V_inf` in dB: [`high_frequency_spread`]'s max minus min.
pub fn v_inf_db(uncertainty: &UncertaintyBox) -> f64 {
    let (lo, hi) = high_frequency_spread(uncertainty);
    hi - lo
}

/// The plant at `(phase deg, gain dB)` on the Nichols chart, as a complex number.
pub fn from_nichols(phase_deg: f64, gain_db: f64) -> Complex64 {
    Complex64::from_polar(10f64.powf(gain_db / 20.0), phase_deg.to_radians())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{Param, edges, grid};

    fn paper_template(w: f64) -> Template {
        let a = UncertaintyBox::paper();
        Template::new(&grid(&a, &Param::ALL, 3).unwrap(), &a.nominal(), w)
    }

    #[test]
    fn template_at_5_rad_s_has_the_papers_extents() {
        let t = paper_template(5.0);
        let ((pmin, pmax), (gmin, gmax)) = t.extents();
        // DESIGN.md: 61.37..76.09 dB and -102.25..-97.94 degrees (two decimals).
        for (got, want) in [(gmin, 61.37), (gmax, 76.09), (pmin, -102.25), (pmax, -97.94)] {
            assert!((got - want).abs() <= 0.005 + 1e-9, "{got} vs {want}");
        }
        assert_eq!(t.points.len(), 59049);
    }

    #[test]
    fn hull_contains_the_boundary_and_every_point() {
        let t = paper_template(50.0);
        let inside = |p: (f64, f64)| {
            let n = t.hull.len();
            (0..n).all(|i| {
                let (a, b) = (t.hull[i], t.hull[(i + 1) % n]);
                (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0) >= -1e-9
            })
        };
        assert!(t.points.iter().all(|&p| inside(p)));
        let (hull, boundary) = (polygon_area(&t.hull), polygon_area(&t.boundary));
        assert!(boundary <= hull + 1e-9 && boundary > 0.5 * hull, "boundary {boundary}, hull {hull}");
        // Every hull vertex is a plant and is on the outline the bounds use.
        assert!(t.hull.iter().all(|v| t.outline.contains(v) && t.points.contains(v)));
        assert!(t.outline.len() < 600, "{}", t.outline.len());
    }

    #[test]
    fn closed_loop_extremes_over_the_outline_equal_those_over_all_plants() {
        // The reason the outline suffices: the extremes of |L/(1+L)| over a template lie on it.
        for w in [1.0, 5.0, 10.0, 50.0] {
            let t = paper_template(w);
            for (shift_phase, shift_gain) in [(-30.0, -60.0), (60.0, -75.0), (-80.0, -50.0), (20.0, 0.0)] {
                let t_db = |&(p, g): &(f64, f64)| {
                    let l = from_nichols(p + shift_phase, g + shift_gain);
                    crate::lti::tf::db((l / (l + 1.0)).norm())
                };
                let range = |pts: &[(f64, f64)]| {
                    pts.iter().map(t_db).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)))
                };
                let (all, out) = (range(&t.points), range(&t.outline));
                assert!((all.0 - out.0).abs() < 0.01 && (all.1 - out.1).abs() < 0.01, "w {w}: {out:?} vs {all:?}");
            }
        }
    }

    #[test]
    fn vertex_and_edge_sampling() {
        let a = UncertaintyBox::paper();
        assert_eq!(vertices(&a).len(), 1024);
        // 10 parameters x 512 edges x 3 inner points, plus the 1024 vertices.
        assert_eq!(edges(&a, 5).len(), 1024 + 10 * 512 * 3);
        // The vertices already give the template's gain extremes at 5 rad/s (G is monotone in
        // most parameters there).
        let t = Template::new(&vertices(&a), &a.nominal(), 5.0);
        let ((_, _), (gmin, gmax)) = t.extents();
        assert!((gmin - 61.37).abs() < 0.01 && (gmax - 76.09).abs() < 0.01, "{gmin} {gmax}");
    }

    #[test]
    fn v_inf_follows_from_the_high_frequency_gain() {
        // By hand: (1.3/1.1)(0.5/0.25)(100/50)((2.13+1.60)/(1.93+1.44))(0.040/0.030)(3/1)(20.1/19.9).
        let want = 20.0
            * ((1.3f64 / 1.1) * 2.0 * 2.0 * ((2.13 + 1.60) / (1.93 + 1.44)) * (0.04 / 0.03) * 3.0 * (20.1 / 19.9))
                .log10();
        assert!((v_inf_db(&UncertaintyBox::paper()) - want).abs() < 1e-9);
        // The template at 1000 rad/s is already nearly that tall.
        let t = paper_template(1000.0);
        let ((_, _), (gmin, gmax)) = t.extents();
        assert!((gmax - gmin - want).abs() < 1.5, "{} vs {want}", gmax - gmin);
    }
}

//! An explored object's profile from its contacted points, and the grooves in it.
//!
//! Every tap is a horizontal sweep that stops where the surface is, so a point's *depth* is
//! how far along the sweep it lies: its horizontal offset across the points' mean direction
//! from the base, signed by the sweep's direction (an error along the beam, as in x_c, then
//! moves a point along that direction and barely changes its depth). The surface is the robust line depth(z) = a + b z through
//! the points (Theil-Sen: the median of the pairwise slopes, then the median intercept), which
//! a minority of points in grooves does not move; a point deeper than the line by more than
//! `min_depth_m` lies in a groove, and consecutive such points (by height) are one groove,
//! bracketed by the surface points below and above it.

/// Why a profile was refused, with the value that was.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ProfileError {
    #[error("exploration profile: profile point {index} is not finite: {point:?}")]
    NonFinitePoint { index: usize, point: [f64; 3] },
    #[error("exploration profile: the sweep direction must be +1 or -1, got {sweep_direction}")]
    SweepDirection { sweep_direction: f64 },
    #[error("exploration profile: the groove depth must be positive, got {min_depth_m}")]
    GrooveDepth { min_depth_m: f64 },
}

/// One contacted point in the profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfilePoint {
    /// Position in the caller's list.
    pub index: usize,
    /// World height z (m).
    pub height_m: f64,
    /// Offset along the sweep, across the points' mean direction (m).
    pub depth_m: f64,
    /// Depth beyond the surface line (m): positive is deeper.
    pub residual_m: f64,
    pub in_groove: bool,
}

/// A groove: consecutive points deeper than the surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Groove {
    /// Heights of its lowest and highest points (m).
    pub bottom_m: f64,
    pub top_m: f64,
    /// Heights of the surface points just below and above it, if any: the groove's edges lie
    /// between these and its points.
    pub below_m: Option<f64>,
    pub above_m: Option<f64>,
    /// Mean depth of its points beyond the surface (m).
    pub depth_m: f64,
    pub points: usize,
}

/// The reconstructed profile, points sorted by height.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    pub points: Vec<ProfilePoint>,
    /// The surface line: depth = offset + slope z.
    pub surface_offset_m: f64,
    pub surface_slope: f64,
    pub grooves: Vec<Groove>,
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(|a, b| a.total_cmp(b));
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

impl Profile {
    /// The profile of world points `points_m` found by sweeps in `sweep_direction` (+1 toward
    /// larger azimuths). Points that are not finite are refused.
    pub fn from_points(
        points_m: &[[f64; 3]],
        sweep_direction: f64,
        min_depth_m: f64,
    ) -> Result<Self, ProfileError> {
        if let Some(i) = points_m
            .iter()
            .position(|p| !p.iter().all(|x| x.is_finite()))
        {
            return Err(ProfileError::NonFinitePoint {
                index: i,
                point: points_m[i],
            });
        }
        if !(sweep_direction == 1.0 || sweep_direction == -1.0) {
            return Err(ProfileError::SweepDirection { sweep_direction });
        }
        if !(min_depth_m.is_finite() && min_depth_m > 0.0) {
            return Err(ProfileError::GrooveDepth { min_depth_m });
        }
        let (sx, sy) = points_m
            .iter()
            .fold((0.0, 0.0), |(x, y), p| (x + p[0], y + p[1]));
        let (sin, cos) = sy.atan2(sx).sin_cos();
        let mut points: Vec<ProfilePoint> = points_m
            .iter()
            .enumerate()
            .map(|(index, p)| ProfilePoint {
                index,
                height_m: p[2],
                depth_m: sweep_direction * (cos * p[1] - sin * p[0]),
                residual_m: 0.0,
                in_groove: false,
            })
            .collect();
        points.sort_by(|a, b| a.height_m.total_cmp(&b.height_m));
        let mut slopes = Vec::new();
        for i in 0..points.len() {
            for j in i + 1..points.len() {
                let dz = points[j].height_m - points[i].height_m;
                if dz.abs() > 1e-9 {
                    slopes.push((points[j].depth_m - points[i].depth_m) / dz);
                }
            }
        }
        let slope = if slopes.is_empty() {
            0.0
        } else {
            median(&mut slopes)
        };
        let mut intercepts: Vec<f64> = points
            .iter()
            .map(|p| p.depth_m - slope * p.height_m)
            .collect();
        let offset = if intercepts.is_empty() {
            0.0
        } else {
            median(&mut intercepts)
        };
        for p in &mut points {
            p.residual_m = p.depth_m - (offset + slope * p.height_m);
            p.in_groove = p.residual_m > min_depth_m;
        }
        let mut grooves = Vec::new();
        let mut i = 0;
        while i < points.len() {
            if !points[i].in_groove {
                i += 1;
                continue;
            }
            let first = i;
            while i < points.len() && points[i].in_groove {
                i += 1;
            }
            let run = &points[first..i];
            grooves.push(Groove {
                bottom_m: run[0].height_m,
                top_m: run[run.len() - 1].height_m,
                below_m: first.checked_sub(1).map(|k| points[k].height_m),
                above_m: points.get(i).map(|p| p.height_m),
                depth_m: run.iter().map(|p| p.residual_m).sum::<f64>() / run.len() as f64,
                points: run.len(),
            });
        }
        Ok(Self {
            points,
            surface_offset_m: offset,
            surface_slope: slope,
            grooves,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on a vertical cylinder of radius `r` at distance `d`, touched by a beam sweeping
    /// toward +azimuth: the beam's line is tangent to the circle, `r_here` in a groove.
    fn tangent_point(d: f64, r_here: f64, z: f64) -> [f64; 3] {
        let angle = (r_here / d).asin();
        // The beam at azimuth -angle (approaching from below) touches at distance d cos(angle).
        let x = d * angle.cos();
        [x * (-angle).cos(), x * (-angle).sin(), z]
    }

    #[test]
    fn a_groove_between_surface_points_is_found_and_bracketed() {
        let heights = [0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09];
        let pts: Vec<_> = heights
            .iter()
            .map(|&z| {
                let r = if (0.057..=0.067).contains(&z) {
                    0.02
                } else {
                    0.03
                };
                tangent_point(0.75, r, z)
            })
            .collect();
        let p = Profile::from_points(&pts, 1.0, 0.004).unwrap();
        assert_eq!(p.grooves.len(), 1);
        let g = p.grooves[0];
        assert_eq!(g.points, 1);
        assert!((g.bottom_m - 0.06).abs() < 1e-12 && (g.top_m - 0.06).abs() < 1e-12);
        assert_eq!(g.below_m, Some(0.05));
        assert_eq!(g.above_m, Some(0.07));
        // The groove is 10 mm deep (to first order in r/d).
        assert!((g.depth_m - 0.01).abs() < 2e-4, "{}", g.depth_m);
        assert!(p.surface_slope.abs() < 1e-9);
    }

    #[test]
    fn a_tilted_surface_is_not_a_groove_and_noise_below_the_depth_is_ignored() {
        // The surface recedes 1 mm per 10 mm of height, with +-1 mm of scatter.
        let scatter = [0.001, -0.001, 0.0005, -0.0005, 0.0, 0.001, -0.001, 0.0];
        let pts: Vec<_> = scatter
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let z = 0.01 * i as f64;
                tangent_point(0.75, 0.03 - 0.1 * z + e, z)
            })
            .collect();
        let p = Profile::from_points(&pts, 1.0, 0.004).unwrap();
        assert!(p.grooves.is_empty(), "{:?}", p.grooves);
        assert!((p.surface_slope - 0.1).abs() < 0.03, "{}", p.surface_slope);
    }

    #[test]
    fn the_sweep_direction_sets_what_is_deeper() {
        let mut pts: Vec<_> = (0..5)
            .map(|i| tangent_point(0.75, 0.03, 0.02 * i as f64))
            .collect();
        pts[3] = tangent_point(0.75, 0.02, 0.06);
        // Mirrored in y: the same object swept toward -azimuth.
        let mirrored: Vec<_> = pts.iter().map(|p| [p[0], -p[1], p[2]]).collect();
        assert_eq!(
            Profile::from_points(&pts, 1.0, 0.004)
                .unwrap()
                .grooves
                .len(),
            1
        );
        assert_eq!(
            Profile::from_points(&mirrored, -1.0, 0.004)
                .unwrap()
                .grooves
                .len(),
            1
        );
        // Swept the other way, a groove would be a bump: nothing is reported.
        assert!(
            Profile::from_points(&pts, -1.0, 0.004)
                .unwrap()
                .grooves
                .is_empty()
        );
    }

    #[test]
    fn bad_points_and_parameters_are_refused() {
        assert!(matches!(
            Profile::from_points(&[[0.7, 0.0, f64::NAN]], 1.0, 0.004),
            Err(ProfileError::NonFinitePoint { index: 0, .. })
        ));
        assert_eq!(
            Profile::from_points(&[[0.7, 0.0, 0.0]], 0.5, 0.004),
            Err(ProfileError::SweepDirection {
                sweep_direction: 0.5
            })
        );
        assert_eq!(
            Profile::from_points(&[[0.7, 0.0, 0.0]], 1.0, 0.0),
            Err(ProfileError::GrooveDepth { min_depth_m: 0.0 })
        );
        let empty = Profile::from_points(&[], 1.0, 0.004).unwrap();
        assert!(empty.points.is_empty() && empty.grooves.is_empty());
    }
}

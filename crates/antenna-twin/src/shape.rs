//! Hermite cubic shape functions: the finite elements' interpolation, and the modal beam's
//! interpolation of its mode shapes between tabulated points.

/// Hermite cubic shape functions on an element of length `l` at xi in [0, 1]: values and
/// derivatives with respect to arc length.
pub(crate) fn hermite(xi: f64, l: f64) -> ([f64; 4], [f64; 4]) {
    let (x2, x3) = (xi * xi, xi * xi * xi);
    let value = [
        1.0 - 3.0 * x2 + 2.0 * x3,
        l * (xi - 2.0 * x2 + x3),
        3.0 * x2 - 2.0 * x3,
        l * (x3 - x2),
    ];
    let slope = [
        (-6.0 * xi + 6.0 * x2) / l,
        1.0 - 4.0 * xi + 3.0 * x2,
        (6.0 * xi - 6.0 * x2) / l,
        3.0 * x2 - 2.0 * xi,
    ];
    (value, slope)
}

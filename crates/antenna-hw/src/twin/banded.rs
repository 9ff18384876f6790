//! Symmetric banded matrices and their Cholesky factorisation.
//!
//! The finite-element matrices of a Hermite beam couple each node's two degrees of freedom
//! with its neighbours' only, so they have half-bandwidth 3. Storing the lower band keeps a
//! factorisation and a solve at O(n) with no allocation after construction.

/// A symmetric matrix of size `n` with half-bandwidth `BW`, lower band stored row by row:
/// entry (i, j) with i - BW <= j <= i lives at `i * (BW + 1) + (j + BW - i)`.
#[derive(Debug, Clone, PartialEq)]
pub struct SymBand<const BW: usize> {
    n: usize,
    data: Vec<f64>,
}

impl<const BW: usize> SymBand<BW> {
    pub fn zeros(n: usize) -> Self {
        Self {
            n,
            data: vec![0.0; n * (BW + 1)],
        }
    }

    pub fn size(&self) -> usize {
        self.n
    }

    #[inline]
    fn index(i: usize, j: usize) -> usize {
        debug_assert!(j <= i && i - j <= BW);
        i * (BW + 1) + (j + BW - i)
    }

    /// Entry (i, j) of the symmetric matrix (zero outside the band).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        if i - j > BW {
            0.0
        } else {
            self.data[Self::index(i, j)]
        }
    }

    /// Add `v` to entry (i, j) (and so to (j, i)).
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        assert!(i - j <= BW, "entry ({i}, {j}) outside the band");
        self.data[Self::index(i, j)] += v;
    }

    /// `a * self + b * other`.
    pub fn combine(&self, a: f64, other: &Self, b: f64) -> Self {
        assert_eq!(self.n, other.n);
        Self {
            n: self.n,
            data: self
                .data
                .iter()
                .zip(&other.data)
                .map(|(x, y)| a * x + b * y)
                .collect(),
        }
    }

    /// `out = self * x`.
    pub fn mul_vec(&self, x: &[f64], out: &mut [f64]) {
        self.mul_vec_combined(x, x, 0.0, out);
    }

    /// `out = self * (x + b y)`, without forming the sum.
    pub fn mul_vec_combined(&self, x: &[f64], y: &[f64], b: f64, out: &mut [f64]) {
        let n = self.n;
        debug_assert!(x.len() == n && y.len() == n && out.len() == n);
        out.fill(0.0);
        for i in 0..n {
            let row = &self.data[i * (BW + 1)..(i + 1) * (BW + 1)];
            let zi = x[i] + b * y[i];
            let mut acc = row[BW] * zi;
            for j in i.saturating_sub(BW)..i {
                let a = row[j + BW - i];
                acc += a * (x[j] + b * y[j]);
                out[j] += a * zi;
            }
            out[i] += acc;
        }
    }

    /// Quadratic form x^T A y.
    pub fn form(&self, x: &[f64], y: &[f64]) -> f64 {
        let mut tmp = vec![0.0; self.n];
        self.mul_vec(y, &mut tmp);
        x.iter().zip(&tmp).map(|(a, b)| a * b).sum()
    }

    /// Cholesky factorisation A = L L^T; fails if A is not positive definite.
    pub fn cholesky(&self) -> Result<BandCholesky<BW>, NotPositiveDefinite> {
        let n = self.n;
        let mut l = self.data.clone();
        for i in 0..n {
            let j0 = i.saturating_sub(BW);
            for j in j0..=i {
                let mut sum = l[Self::index(i, j)];
                let k0 = j0.max(j.saturating_sub(BW));
                for k in k0..j {
                    sum -= l[Self::index(i, k)] * l[Self::index(j, k)];
                }
                if i == j {
                    if sum.is_nan() || sum <= 0.0 || sum.is_infinite() {
                        return Err(NotPositiveDefinite { row: i });
                    }
                    l[Self::index(i, i)] = sum.sqrt();
                } else {
                    l[Self::index(i, j)] = sum / l[Self::index(j, j)];
                }
            }
        }
        let inv_diag = (0..n).map(|i| 1.0 / l[Self::index(i, i)]).collect();
        Ok(BandCholesky { n, l, inv_diag })
    }
}

/// The matrix was not positive definite (reported at the failing row).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("matrix is not positive definite (pivot {row})")]
pub struct NotPositiveDefinite {
    pub row: usize,
}

/// The Cholesky factor of a [`SymBand`].
#[derive(Debug, Clone, PartialEq)]
pub struct BandCholesky<const BW: usize> {
    n: usize,
    l: Vec<f64>,
    inv_diag: Vec<f64>,
}

impl<const BW: usize> BandCholesky<BW> {
    /// Solve A x = b in place.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let n = self.n;
        debug_assert_eq!(b.len(), n);
        // Forward: L y = b.
        for i in 0..n {
            let row = &self.l[i * (BW + 1)..(i + 1) * (BW + 1)];
            let j0 = i.saturating_sub(BW);
            let mut sum = b[i];
            for j in j0..i {
                sum -= row[j + BW - i] * b[j];
            }
            b[i] = sum * self.inv_diag[i];
        }
        // Backward: L^T x = y.
        for i in (0..n).rev() {
            let xi = b[i] * self.inv_diag[i];
            b[i] = xi;
            let row = &self.l[i * (BW + 1)..(i + 1) * (BW + 1)];
            let j0 = i.saturating_sub(BW);
            for j in j0..i {
                b[j] -= row[j + BW - i] * xi;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test_matrix(n: usize) -> SymBand<3> {
        let mut a = SymBand::<3>::zeros(n);
        for i in 0..n {
            a.add(i, i, 10.0 + i as f64);
            for d in 1..=3 {
                if i >= d {
                    a.add(i, i - d, 1.0 / (d as f64 + i as f64 * 0.1));
                }
            }
        }
        a
    }

    #[test]
    fn solve_inverts_mul() {
        let a = test_matrix(37);
        let x: Vec<f64> = (0..37).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b = vec![0.0; 37];
        a.mul_vec(&x, &mut b);
        let chol = a.cholesky().unwrap();
        chol.solve_in_place(&mut b);
        for (u, v) in x.iter().zip(&b) {
            assert!((u - v).abs() < 1e-12);
        }
    }

    #[test]
    fn mul_matches_dense_symmetric_product() {
        let a = test_matrix(9);
        let x: Vec<f64> = (0..9).map(|i| i as f64 - 3.0).collect();
        let mut y = vec![0.0; 9];
        a.mul_vec(&x, &mut y);
        for i in 0..9 {
            let dense: f64 = (0..9).map(|j| a.get(i, j) * x[j]).sum();
            assert!((dense - y[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn indefinite_matrix_is_refused() {
        let mut a = SymBand::<3>::zeros(3);
        a.add(0, 0, 1.0);
        a.add(1, 1, -1.0);
        a.add(2, 2, 1.0);
        assert_eq!(a.cholesky().unwrap_err().row, 1);
    }
}

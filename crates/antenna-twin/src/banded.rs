//! Symmetric block-tridiagonal matrices with 2 x 2 blocks, and their block Cholesky (LDL^T)
//! factorisation.
//!
//! The finite-element matrices of a Hermite beam couple each node's two degrees of freedom
//! (deflection, slope) with the neighbouring nodes' only: a banded matrix of half-bandwidth 3
//! whose band is made of 2 x 2 blocks. Working block by block keeps a factorisation and a
//! solve at O(n), allocation free, and shortens the chain of dependent operations that bounds
//! the speed of a triangular solve (one 2 x 2 block per node instead of one row per unknown).
//! Coordinates are ordered node by node: (w_0, w'_0, w_1, w'_1, ...).

/// A symmetric 2 x 2 block (a, b; b, c).
type Sym2 = [f64; 3];
/// A general 2 x 2 block, row major.
type Mat2 = [f64; 4];

#[inline]
fn sym_mul(s: &Sym2, x: [f64; 2]) -> [f64; 2] {
    [s[0] * x[0] + s[1] * x[1], s[1] * x[0] + s[2] * x[1]]
}
#[inline]
fn mat_mul(m: &Mat2, x: [f64; 2]) -> [f64; 2] {
    [m[0] * x[0] + m[1] * x[1], m[2] * x[0] + m[3] * x[1]]
}
#[inline]
fn mat_t_mul(m: &Mat2, x: [f64; 2]) -> [f64; 2] {
    [m[0] * x[0] + m[2] * x[1], m[1] * x[0] + m[3] * x[1]]
}

/// A symmetric block-tridiagonal matrix: diagonal blocks D_i and couplings E_i between node i
/// (rows) and node i + 1 (columns).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BlockTridiagonal {
    diag: Vec<Sym2>,
    off: Vec<Mat2>,
}

impl BlockTridiagonal {
    /// The zero matrix with `nodes` blocks (size 2 * nodes).
    pub fn zeros(nodes: usize) -> Self {
        Self {
            diag: vec![[0.0; 3]; nodes],
            off: vec![[0.0; 4]; nodes.saturating_sub(1)],
        }
    }

    pub fn size(&self) -> usize {
        2 * self.diag.len()
    }

    /// Add `v` to entry (i, j) (and so to (j, i)); the entry must lie in the block band.
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        let (bi, bj) = (i / 2, j / 2);
        if bi == bj {
            let k = (i % 2) + (j % 2);
            self.diag[bi][k] += v;
        } else {
            assert_eq!(bj, bi + 1, "entry ({i}, {j}) outside the block band");
            self.off[bi][2 * (i % 2) + (j % 2)] += v;
        }
    }

    /// Entry (i, j) of the symmetric matrix (zero outside the band).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        let (bi, bj) = (i / 2, j / 2);
        if bi == bj {
            self.diag[bi][(i % 2) + (j % 2)]
        } else if bj == bi + 1 {
            self.off[bi][2 * (i % 2) + (j % 2)]
        } else {
            0.0
        }
    }

    /// `a * self + b * other`.
    pub fn combine(&self, a: f64, other: &Self, b: f64) -> Self {
        let mix = |x: &[f64], y: &[f64], out: &mut [f64]| {
            for ((o, x), y) in out.iter_mut().zip(x).zip(y) {
                *o = a * x + b * y;
            }
        };
        let mut out = self.clone();
        for (o, (x, y)) in out.diag.iter_mut().zip(self.diag.iter().zip(&other.diag)) {
            mix(x, y, o);
        }
        for (o, (x, y)) in out.off.iter_mut().zip(self.off.iter().zip(&other.off)) {
            mix(x, y, o);
        }
        out
    }

    /// `out = self * (x + b y)`, without forming the sum.
    pub fn mul_vec_combined(&self, x: &[f64], y: &[f64], b: f64, out: &mut [f64]) {
        let n = self.diag.len();
        assert!(n > 0 && x.len() == 2 * n && y.len() == 2 * n && out.len() == 2 * n);
        assert_eq!(self.off.len(), n - 1);
        let z = |i: usize| [x[2 * i] + b * y[2 * i], x[2 * i + 1] + b * y[2 * i + 1]];
        // Carry z_i and the coupling E_{i-1}^T z_{i-1} from block to block.
        let mut current = z(0);
        let mut from_below = [0.0; 2];
        for (i, (d, e)) in self.diag.iter().zip(&self.off).enumerate() {
            let next = z(i + 1);
            let own = sym_mul(d, current);
            let above = mat_mul(e, next);
            out[2 * i] = own[0] + above[0] + from_below[0];
            out[2 * i + 1] = own[1] + above[1] + from_below[1];
            from_below = mat_t_mul(e, current);
            current = next;
        }
        let own = sym_mul(&self.diag[n - 1], current);
        out[2 * n - 2] = own[0] + from_below[0];
        out[2 * n - 1] = own[1] + from_below[1];
    }

    /// Both planes at once: `out[k] = self * (x[k] + b y[k])` for k = 0, 1. Each block of the
    /// matrix is loaded once for the two products.
    pub fn mul_vec_combined_pair(
        &self,
        x: [&[f64]; 2],
        y: [&[f64]; 2],
        b: f64,
        out: [&mut [f64]; 2],
    ) {
        let n = self.diag.len();
        let [o0, o1] = out;
        assert!(n > 0 && self.off.len() == n - 1);
        assert!(
            x.iter().chain(&y).all(|v| v.len() == 2 * n) && o0.len() == 2 * n && o1.len() == 2 * n
        );
        let z = |k: usize, i: usize| {
            [
                x[k][2 * i] + b * y[k][2 * i],
                x[k][2 * i + 1] + b * y[k][2 * i + 1],
            ]
        };
        let mut current = [z(0, 0), z(1, 0)];
        let mut from_below = [[0.0; 2]; 2];
        for (i, (d, e)) in self.diag.iter().zip(&self.off).enumerate() {
            let next = [z(0, i + 1), z(1, i + 1)];
            for (k, o) in [&mut *o0, &mut *o1].into_iter().enumerate() {
                let own = sym_mul(d, current[k]);
                let above = mat_mul(e, next[k]);
                o[2 * i] = own[0] + above[0] + from_below[k][0];
                o[2 * i + 1] = own[1] + above[1] + from_below[k][1];
                from_below[k] = mat_t_mul(e, current[k]);
            }
            current = next;
        }
        for (k, o) in [o0, o1].into_iter().enumerate() {
            let own = sym_mul(&self.diag[n - 1], current[k]);
            o[2 * n - 2] = own[0] + from_below[k][0];
            o[2 * n - 1] = own[1] + from_below[k][1];
        }
    }

    /// `out = self * x`.
    pub fn mul_vec(&self, x: &[f64], out: &mut [f64]) {
        self.mul_vec_combined(x, x, 0.0, out);
    }

    /// x^T A x, allocation free.
    pub fn quadratic_form(&self, x: &[f64]) -> f64 {
        let n = self.diag.len();
        assert_eq!(x.len(), 2 * n);
        let (mut diag_sum, mut off_sum) = (0.0, 0.0);
        for (i, xi) in x.chunks_exact(2).enumerate() {
            let d = &self.diag[i];
            diag_sum += d[0] * xi[0] * xi[0] + 2.0 * d[1] * xi[0] * xi[1] + d[2] * xi[1] * xi[1];
            if i + 1 < n {
                let e = &self.off[i];
                let (u, v) = (x[2 * i + 2], x[2 * i + 3]);
                off_sum += xi[0] * (e[0] * u + e[1] * v) + xi[1] * (e[2] * u + e[3] * v);
            }
        }
        diag_sum + 2.0 * off_sum
    }

    /// x^T A x + y^T A y in one pass (the two bending planes share their matrices).
    pub fn quadratic_form_pair(&self, x: &[f64], y: &[f64]) -> f64 {
        let n = self.diag.len();
        assert!(x.len() == 2 * n && y.len() == 2 * n && self.off.len() + 1 == n);
        let (mut d_sum, mut o_sum) = ([0.0; 2], [0.0; 2]);
        let blocks = x
            .chunks_exact(2)
            .zip(y.chunks_exact(2))
            .zip(&self.diag)
            .enumerate();
        for (i, ((xi, yi), d)) in blocks {
            d_sum[0] += d[0] * xi[0] * xi[0] + 2.0 * d[1] * xi[0] * xi[1] + d[2] * xi[1] * xi[1];
            d_sum[1] += d[0] * yi[0] * yi[0] + 2.0 * d[1] * yi[0] * yi[1] + d[2] * yi[1] * yi[1];
            if let Some(e) = self.off.get(i) {
                let (xu, xv) = (x[2 * i + 2], x[2 * i + 3]);
                let (yu, yv) = (y[2 * i + 2], y[2 * i + 3]);
                o_sum[0] += xi[0] * (e[0] * xu + e[1] * xv) + xi[1] * (e[2] * xu + e[3] * xv);
                o_sum[1] += yi[0] * (e[0] * yu + e[1] * yv) + yi[1] * (e[2] * yu + e[3] * yv);
            }
        }
        (d_sum[0] + d_sum[1]) + 2.0 * (o_sum[0] + o_sum[1])
    }

    /// Block Cholesky (LDL^T) factorisation; fails if the matrix is not positive definite.
    pub fn factor(&self) -> Result<BlockFactor, NotPositiveDefinite> {
        let n = self.diag.len();
        let mut schur_inv = Vec::with_capacity(n);
        let mut lower = Vec::with_capacity(n);
        let mut upper = Vec::with_capacity(n);
        let mut s: Sym2 = self.diag[0];
        for i in 0..n {
            if i > 0 {
                // S_i = D_i - E^T S_{i-1}^-1 E with E = off[i - 1].
                let e = &self.off[i - 1];
                let si: &Sym2 = &schur_inv[i - 1];
                // G = E^T S^-1 (2 x 2), L_{i,i-1}.
                let g: Mat2 = [
                    e[0] * si[0] + e[2] * si[1],
                    e[0] * si[1] + e[2] * si[2],
                    e[1] * si[0] + e[3] * si[1],
                    e[1] * si[1] + e[3] * si[2],
                ];
                let d = &self.diag[i];
                s = [
                    d[0] - (g[0] * e[0] + g[1] * e[2]),
                    d[1] - (g[0] * e[1] + g[1] * e[3]),
                    d[2] - (g[2] * e[1] + g[3] * e[3]),
                ];
                lower.push(g);
            }
            let det = s[0] * s[2] - s[1] * s[1];
            if s[0].is_nan() || s[0] <= 0.0 || det.is_nan() || det <= 0.0 || !det.is_finite() {
                return Err(NotPositiveDefinite { row: 2 * i });
            }
            schur_inv.push([s[2] / det, -s[1] / det, s[0] / det]);
        }
        for i in 0..n.saturating_sub(1) {
            // H_i = S_i^-1 E_i = G_{i+1}^T.
            let g = &lower[i];
            upper.push([g[0], g[2], g[1], g[3]]);
        }
        Ok(BlockFactor {
            schur_inv,
            lower,
            upper,
        })
    }
}

/// The matrix was not positive definite (reported at the failing row).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("matrix is not positive definite (pivot {row})")]
pub struct NotPositiveDefinite {
    pub row: usize,
}

/// The block LDL^T factor: Schur complement inverses S_i^-1, L_{i,i-1} = E^T S^-1 and its
/// transpose.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BlockFactor {
    schur_inv: Vec<Sym2>,
    lower: Vec<Mat2>,
    upper: Vec<Mat2>,
}

impl BlockFactor {
    /// Solve A x = b in place.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let n = self.schur_inv.len();
        debug_assert_eq!(b.len(), 2 * n);
        let mut prev = [b[0], b[1]];
        for i in 1..n {
            let g = mat_mul(&self.lower[i - 1], prev);
            prev = [b[2 * i] - g[0], b[2 * i + 1] - g[1]];
            b[2 * i] = prev[0];
            b[2 * i + 1] = prev[1];
        }
        let mut next = sym_mul(&self.schur_inv[n - 1], [b[2 * n - 2], b[2 * n - 1]]);
        b[2 * n - 2] = next[0];
        b[2 * n - 1] = next[1];
        for i in (0..n - 1).rev() {
            let c = sym_mul(&self.schur_inv[i], [b[2 * i], b[2 * i + 1]]);
            let h = mat_mul(&self.upper[i], next);
            next = [c[0] - h[0], c[1] - h[1]];
            b[2 * i] = next[0];
            b[2 * i + 1] = next[1];
        }
    }

    /// Solve A x = b and A y = c together: two independent chains interleave, so two solves
    /// cost about one.
    pub fn solve_pair_in_place(&self, b: &mut [f64], c: &mut [f64]) {
        let n = self.schur_inv.len();
        debug_assert!(b.len() == 2 * n && c.len() == 2 * n);
        let (mut pb, mut pc) = ([b[0], b[1]], [c[0], c[1]]);
        for i in 1..n {
            let l = &self.lower[i - 1];
            let (gb, gc) = (mat_mul(l, pb), mat_mul(l, pc));
            pb = [b[2 * i] - gb[0], b[2 * i + 1] - gb[1]];
            pc = [c[2 * i] - gc[0], c[2 * i + 1] - gc[1]];
            b[2 * i..2 * i + 2].copy_from_slice(&pb);
            c[2 * i..2 * i + 2].copy_from_slice(&pc);
        }
        let last = &self.schur_inv[n - 1];
        let mut nb = sym_mul(last, [b[2 * n - 2], b[2 * n - 1]]);
        let mut nc = sym_mul(last, [c[2 * n - 2], c[2 * n - 1]]);
        b[2 * n - 2..].copy_from_slice(&nb);
        c[2 * n - 2..].copy_from_slice(&nc);
        for i in (0..n - 1).rev() {
            let (si, u) = (&self.schur_inv[i], &self.upper[i]);
            let cb = sym_mul(si, [b[2 * i], b[2 * i + 1]]);
            let cc = sym_mul(si, [c[2 * i], c[2 * i + 1]]);
            let (hb, hc) = (mat_mul(u, nb), mat_mul(u, nc));
            nb = [cb[0] - hb[0], cb[1] - hb[1]];
            nc = [cc[0] - hc[0], cc[1] - hc[1]];
            b[2 * i..2 * i + 2].copy_from_slice(&nb);
            c[2 * i..2 * i + 2].copy_from_slice(&nc);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test_matrix(nodes: usize) -> BlockTridiagonal {
        let n = 2 * nodes;
        let mut a = BlockTridiagonal::zeros(nodes);
        for i in 0..n {
            a.add(i, i, 10.0 + i as f64);
            for d in 1..=3 {
                if i >= d && (i / 2) - ((i - d) / 2) <= 1 {
                    a.add(i, i - d, 1.0 / (d as f64 + i as f64 * 0.1));
                }
            }
        }
        a
    }

    #[test]
    fn solve_inverts_mul_and_pair_solve_matches() {
        let a = test_matrix(19);
        let n = a.size();
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let y: Vec<f64> = (0..n).map(|i| (i as f64 * 0.11).cos()).collect();
        let (mut b, mut c) = (vec![0.0; n], vec![0.0; n]);
        a.mul_vec(&x, &mut b);
        a.mul_vec(&y, &mut c);
        let f = a.factor().unwrap();
        let mut b1 = b.clone();
        f.solve_in_place(&mut b1);
        f.solve_pair_in_place(&mut b, &mut c);
        for i in 0..n {
            assert!((b1[i] - x[i]).abs() < 1e-12);
            assert!((b[i] - x[i]).abs() < 1e-12);
            assert!((c[i] - y[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn mul_and_form_match_the_dense_symmetric_matrix() {
        let a = test_matrix(5);
        let n = a.size();
        let x: Vec<f64> = (0..n).map(|i| i as f64 - 3.0).collect();
        let mut y = vec![0.0; n];
        a.mul_vec(&x, &mut y);
        for i in 0..n {
            let dense: f64 = (0..n).map(|j| a.get(i, j) * x[j]).sum();
            assert!((dense - y[i]).abs() < 1e-12);
        }
        let form: f64 = x.iter().zip(&y).map(|(a, b)| a * b).sum();
        assert!((a.quadratic_form(&x) - form).abs() < 1e-10);
        let z: Vec<f64> = x.iter().map(|v| 0.5 * v + 1.0).collect();
        let (mut p0, mut p1, mut q0, mut q1) =
            (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        a.mul_vec_combined(&x, &z, 0.3, &mut p0);
        a.mul_vec_combined(&z, &x, 0.3, &mut p1);
        a.mul_vec_combined_pair([&x, &z], [&z, &x], 0.3, [&mut q0, &mut q1]);
        assert!(
            p0.iter()
                .zip(&q0)
                .chain(p1.iter().zip(&q1))
                .all(|(a, b)| (a - b).abs() < 1e-12)
        );
        let pair = a.quadratic_form(&x) + a.quadratic_form(&z);
        assert!((a.quadratic_form_pair(&x, &z) - pair).abs() < 1e-10);
    }

    #[test]
    fn indefinite_matrix_is_refused() {
        let mut a = BlockTridiagonal::zeros(2);
        a.add(0, 0, 1.0);
        a.add(1, 1, 1.0);
        a.add(2, 2, -1.0);
        a.add(3, 3, 1.0);
        assert_eq!(a.factor().unwrap_err().row, 2);
    }
}

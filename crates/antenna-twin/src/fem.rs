//! Euler-Bernoulli finite elements: Hermite cubic elements with consistent mass, clamped at
//! the base, in one bending plane.

use antenna_core::config::{BeamConfig, DampingConfig};
use nalgebra::DMatrix;

use super::banded::{BlockFactor, BlockTridiagonal};
use super::beam::{BeamModel, Interpolation, StepSlot, dot};
use crate::shape::hermite;
use crate::{FemError, FemMatrix};

/// Number of clamped-beam modes computed at construction (the damped ones and a margin).
const MODES_COMPUTED: usize = 6;
/// Modes whose damping ratio is set exactly.
const DAMPED_MODES: usize = 3;

/// The finite-element beam of one plane.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct FiniteElementBeam {
    elements: usize,
    element_length: f64,
    length: f64,
    mass: BlockTridiagonal,
    stiffness: BlockTridiagonal,
    /// int N'^T N' dx: 0.5 q^T G q is the foreshortening of the inextensible beam.
    geometric: BlockTridiagonal,
    stiffness_factor: BlockFactor,
    mass_factor: BlockFactor,
    rigid_coupling: Vec<f64>,
    translation_coupling: Vec<f64>,
    unit_load: Vec<f64>,
    total_mass: f64,
    first_moment: f64,
    rigid_inertia: f64,
    frequencies: Vec<f64>,
    segment_bounds: Vec<f64>,
    /// Damping C = b K + U diag(d) U^T with U = M Phi (first modes, mass-normalised).
    stiffness_damping: f64,
    modal_u: Vec<Vec<f64>>,
    modal_d: Vec<f64>,
    /// The same U stored row by row ([u_1(i), u_2(i), u_3(i)], zero-padded), so that the
    /// three dot products and the three updates each take one pass.
    u_rows: Vec<[f64; DAMPED_MODES]>,
    /// diag(d), zero-padded.
    d_padded: [f64; DAMPED_MODES],
    steps: [Option<StepMatrix>; 2],
}

/// S = B + U E U^T with B banded; S^-1 r = y - Z W U^T y where y = B^-1 r.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct StepMatrix {
    banded: BlockFactor,
    /// Z = B^-1 U row by row (zero-padded) and W (3 x 3, zero-padded).
    z_rows: Vec<[f64; DAMPED_MODES]>,
    w: [[f64; DAMPED_MODES]; DAMPED_MODES],
    modal: bool,
}

impl FiniteElementBeam {
    pub fn new(beam: &BeamConfig, elements: usize) -> Result<Self, FemError> {
        if elements == 0 {
            return Err(FemError::NoElements);
        }
        let n = 2 * elements;
        let le = beam.length_m / elements as f64;
        let ei = beam.flexural_rigidity();
        let rho = beam.density_kg_per_m;
        let ke = element_stiffness(ei, le);
        let me = element_mass(rho, le);
        let load_e = [le / 2.0, le * le / 12.0, le / 2.0, -le * le / 12.0];
        let mut mass = BlockTridiagonal::zeros(elements);
        let mut stiffness = BlockTridiagonal::zeros(elements);
        let mut geometric = BlockTridiagonal::zeros(elements);
        let ge = element_geometric(le);
        let mut rigid_coupling = vec![0.0; n];
        let mut translation_coupling = vec![0.0; n];
        let mut unit_load = vec![0.0; n];
        let (mut total_mass, mut first_moment, mut rigid_inertia) = (0.0, 0.0, 0.0);
        for e in 0..elements {
            let xa = e as f64 * le;
            let r = [xa, 1.0, xa + le, 1.0];
            let t = [1.0, 0.0, 1.0, 0.0];
            let dofs = element_dofs(e);
            for a in 0..4 {
                let (mut mr, mut mt) = (0.0, 0.0);
                for b in 0..4 {
                    mr += me[a][b] * r[b];
                    mt += me[a][b] * t[b];
                    total_mass += t[a] * me[a][b] * t[b];
                    first_moment += t[a] * me[a][b] * r[b];
                    rigid_inertia += r[a] * me[a][b] * r[b];
                }
                let Some(ga) = dofs[a] else { continue };
                rigid_coupling[ga] += mr;
                translation_coupling[ga] += mt;
                unit_load[ga] += load_e[a];
                for b in 0..=a {
                    if let Some(gb) = dofs[b] {
                        mass.add(ga, gb, me[a][b]);
                        stiffness.add(ga, gb, ke[a][b]);
                        geometric.add(ga, gb, ge[a][b]);
                    }
                }
            }
        }
        // The tip mass: a point mass on the last node's deflection, so it enters the mass
        // matrix, the rigid-body couplings (at arm l) and the weight (as rho times a load
        // vector, which carries m / rho at the tip).
        let m_tip = beam.tip_mass_kg;
        let tip = 2 * (elements - 1);
        let l = beam.length_m;
        mass.add(tip, tip, m_tip);
        rigid_coupling[tip] += m_tip * l;
        translation_coupling[tip] += m_tip;
        unit_load[tip] += m_tip / rho;
        total_mass += m_tip;
        first_moment += m_tip * l;
        rigid_inertia += m_tip * l * l;
        let stiffness_factor = stiffness
            .factor()
            .map_err(|e| FemError::NotPositiveDefinite {
                matrix: FemMatrix::Stiffness,
                pivot: e.row,
            })?;
        let mass_factor = mass.factor().map_err(|e| FemError::NotPositiveDefinite {
            matrix: FemMatrix::Mass,
            pivot: e.row,
        })?;
        let (frequencies, modes) =
            lowest_modes(&mass, &stiffness, &stiffness_factor, MODES_COMPUTED.min(n))?;
        let mut model = Self {
            elements,
            element_length: le,
            length: beam.length_m,
            mass,
            stiffness,
            geometric,
            stiffness_factor,
            mass_factor,
            rigid_coupling,
            translation_coupling,
            unit_load,
            total_mass,
            first_moment,
            rigid_inertia,
            frequencies,
            segment_bounds: (0..=elements).map(|e| e as f64 * le).collect(),
            stiffness_damping: 0.0,
            modal_u: Vec::new(),
            modal_d: Vec::new(),
            u_rows: Vec::new(),
            d_padded: [0.0; DAMPED_MODES],
            steps: [None, None],
        };
        model.set_damping(&beam.damping, &modes);
        Ok(model)
    }

    /// Damping rule (see [`DampingConfig`]): exact ratios on the first three modes,
    /// stiffness-proportional above, matched at mode 3.
    fn set_damping(&mut self, damping: &DampingConfig, modes: &[Vec<f64>]) {
        if !damping.enabled {
            return;
        }
        let k_damped = DAMPED_MODES.min(modes.len());
        let last = k_damped - 1;
        let b = 2.0 * damping.mode_damping_ratios[last] / self.frequencies[last];
        self.stiffness_damping = b;
        let n = self.dofs();
        for k in 0..k_damped {
            let w = self.frequencies[k];
            let d = 2.0 * damping.mode_damping_ratios[k] * w - b * w * w;
            let mut u = vec![0.0; n];
            self.mass.mul_vec(&modes[k], &mut u);
            self.modal_u.push(u);
            self.modal_d.push(d);
        }
        self.u_rows = (0..n)
            .map(|i| std::array::from_fn(|k| self.modal_u.get(k).map_or(0.0, |u| u[i])))
            .collect();
        self.d_padded = std::array::from_fn(|k| self.modal_d.get(k).copied().unwrap_or(0.0));
    }

    pub fn elements(&self) -> usize {
        self.elements
    }

    /// Damping ratio that the damping model gives a clamped-beam mode of frequency `omega`
    /// that is not one of the exactly damped ones.
    pub fn stiffness_proportional_ratio(&self, omega: f64) -> f64 {
        0.5 * self.stiffness_damping * omega
    }
}

impl FiniteElementBeam {
    /// y <- y - Z W U^T y: the low-rank modal damping term of the step matrix (Woodbury).
    fn modal_correction(&self, step: &StepMatrix, y: &mut [f64]) {
        if !step.modal {
            return;
        }
        let uty = rows_dot(&self.u_rows, y);
        let c: [f64; DAMPED_MODES] =
            std::array::from_fn(|j| (0..DAMPED_MODES).map(|i| step.w[j][i] * uty[i]).sum());
        for (yi, z) in y.iter_mut().zip(&step.z_rows) {
            *yi -= z[0] * c[0] + z[1] * c[1] + z[2] * c[2];
        }
    }
}

impl FiniteElementBeam {
    /// [`Self::modal_correction`] of both planes, reading U and Z once.
    fn modal_correction_pair(&self, step: &StepMatrix, a: &mut [f64], b: &mut [f64]) {
        if !step.modal {
            return;
        }
        let (ua, ub) = rows_dot_pair(&self.u_rows, a, b);
        let ca: [f64; DAMPED_MODES] =
            std::array::from_fn(|j| (0..DAMPED_MODES).map(|i| step.w[j][i] * ua[i]).sum());
        let cb: [f64; DAMPED_MODES] =
            std::array::from_fn(|j| (0..DAMPED_MODES).map(|i| step.w[j][i] * ub[i]).sum());
        for ((ai, bi), z) in a.iter_mut().zip(b.iter_mut()).zip(&step.z_rows) {
            *ai -= z[0] * ca[0] + z[1] * ca[1] + z[2] * ca[2];
            *bi -= z[0] * cb[0] + z[1] * cb[1] + z[2] * cb[2];
        }
    }
}

/// U^T a and U^T b in one pass over U.
#[inline]
fn rows_dot_pair(
    rows: &[[f64; DAMPED_MODES]],
    a: &[f64],
    b: &[f64],
) -> ([f64; DAMPED_MODES], [f64; DAMPED_MODES]) {
    let (mut sa, mut sb) = ([0.0; DAMPED_MODES], [0.0; DAMPED_MODES]);
    for ((r, x), y) in rows.iter().zip(a).zip(b) {
        for k in 0..DAMPED_MODES {
            sa[k] += r[k] * x;
            sb[k] += r[k] * y;
        }
    }
    (sa, sb)
}

/// U^T x for U stored row by row, with two rows per iteration so that six independent sums
/// (not three long chains) carry the work.
#[inline]
fn rows_dot(rows: &[[f64; DAMPED_MODES]], x: &[f64]) -> [f64; DAMPED_MODES] {
    let mut even = [0.0; DAMPED_MODES];
    let mut odd = [0.0; DAMPED_MODES];
    let pairs = rows.chunks_exact(2).zip(x.chunks_exact(2));
    for (r, xv) in pairs {
        for k in 0..DAMPED_MODES {
            even[k] += r[0][k] * xv[0];
            odd[k] += r[1][k] * xv[1];
        }
    }
    if rows.len() % 2 == 1 {
        let (r, xv) = (rows[rows.len() - 1], x[x.len() - 1]);
        for k in 0..DAMPED_MODES {
            even[k] += r[k] * xv;
        }
    }
    std::array::from_fn(|k| even[k] + odd[k])
}

fn element_dofs(e: usize) -> [Option<usize>; 4] {
    let a = if e == 0 {
        [None, None]
    } else {
        [Some(2 * (e - 1)), Some(2 * (e - 1) + 1)]
    };
    [a[0], a[1], Some(2 * e), Some(2 * e + 1)]
}

fn element_stiffness(ei: f64, l: f64) -> [[f64; 4]; 4] {
    let k = ei / l.powi(3);
    let (l2, l1) = (l * l, l);
    [
        [12.0 * k, 6.0 * l1 * k, -12.0 * k, 6.0 * l1 * k],
        [6.0 * l1 * k, 4.0 * l2 * k, -6.0 * l1 * k, 2.0 * l2 * k],
        [-12.0 * k, -6.0 * l1 * k, 12.0 * k, -6.0 * l1 * k],
        [6.0 * l1 * k, 2.0 * l2 * k, -6.0 * l1 * k, 4.0 * l2 * k],
    ]
}

fn element_geometric(l: f64) -> [[f64; 4]; 4] {
    let g = 1.0 / (30.0 * l);
    let l2 = l * l;
    [
        [36.0 * g, 3.0 * l * g, -36.0 * g, 3.0 * l * g],
        [3.0 * l * g, 4.0 * l2 * g, -3.0 * l * g, -l2 * g],
        [-36.0 * g, -3.0 * l * g, 36.0 * g, -3.0 * l * g],
        [3.0 * l * g, -l2 * g, -3.0 * l * g, 4.0 * l2 * g],
    ]
}

fn element_mass(rho: f64, l: f64) -> [[f64; 4]; 4] {
    let m = rho * l / 420.0;
    let l2 = l * l;
    [
        [156.0 * m, 22.0 * l * m, 54.0 * m, -13.0 * l * m],
        [22.0 * l * m, 4.0 * l2 * m, 13.0 * l * m, -3.0 * l2 * m],
        [54.0 * m, 13.0 * l * m, 156.0 * m, -22.0 * l * m],
        [-13.0 * l * m, -3.0 * l2 * m, -22.0 * l * m, 4.0 * l2 * m],
    ]
}

/// Lowest `count` eigenpairs of K phi = w^2 M phi by subspace iteration with the banded
/// factor of K; modes are mass-normalised. O(n) per iteration, so fine meshes stay cheap.
fn lowest_modes(
    mass: &BlockTridiagonal,
    stiffness: &BlockTridiagonal,
    stiffness_factor: &BlockFactor,
    count: usize,
) -> Result<(Vec<f64>, Vec<Vec<f64>>), FemError> {
    let n = mass.size();
    let q = (2 * count).max(count + 4).min(n);
    // Deterministic start vectors.
    let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut x: Vec<Vec<f64>> = (0..q)
        .map(|_| {
            (0..n)
                .map(|_| {
                    seed = seed
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
                })
                .collect()
        })
        .collect();
    let mut eigenvalues = vec![0.0; q];
    let mut tmp = vec![0.0; n];
    for _ in 0..200 {
        let y: Vec<Vec<f64>> = x
            .iter()
            .map(|xj| {
                let mut yj = vec![0.0; n];
                mass.mul_vec(xj, &mut yj);
                stiffness_factor.solve_in_place(&mut yj);
                yj
            })
            .collect();
        let mut kr = DMatrix::<f64>::zeros(q, q);
        let mut mr = DMatrix::<f64>::zeros(q, q);
        for j in 0..q {
            stiffness.mul_vec(&y[j], &mut tmp);
            for i in 0..q {
                kr[(i, j)] = dot(&y[i], &tmp);
            }
            mass.mul_vec(&y[j], &mut tmp);
            for i in 0..q {
                mr[(i, j)] = dot(&y[i], &tmp);
            }
        }
        let kr = (&kr + kr.transpose()) * 0.5;
        let mr = (&mr + mr.transpose()) * 0.5;
        let l = mr
            .clone()
            .cholesky()
            .ok_or(FemError::RitzMassNotPositiveDefinite)?
            .l();
        let l_inv = l.clone().try_inverse().ok_or(FemError::SingularRitzBasis)?;
        let a = &l_inv * kr * l_inv.transpose();
        let eig = nalgebra::SymmetricEigen::new((&a + a.transpose()) * 0.5);
        let mut order: Vec<usize> = (0..q).collect();
        order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
        let qmat = l_inv.transpose() * &eig.eigenvectors;
        let new_x: Vec<Vec<f64>> = order
            .iter()
            .map(|&c| {
                (0..n)
                    .map(|r| (0..q).map(|k| y[k][r] * qmat[(k, c)]).sum())
                    .collect()
            })
            .collect();
        let new_eigs: Vec<f64> = order.iter().map(|&c| eig.eigenvalues[c]).collect();
        let converged = new_eigs[..count]
            .iter()
            .zip(&eigenvalues[..count])
            .all(|(a, b)| (a - b).abs() <= 1e-13 * a.abs());
        x = new_x;
        eigenvalues = new_eigs;
        if converged {
            break;
        }
    }
    let freqs = eigenvalues[..count]
        .iter()
        .map(|l| l.max(0.0).sqrt())
        .collect();
    x.truncate(count);
    Ok((freqs, x))
}

impl BeamModel for FiniteElementBeam {
    type Coordinates = Vec<f64>;
    type Unknowns = Vec<f64>;
    fn coordinates(&self) -> Self::Coordinates {
        vec![0.0; self.dofs()]
    }
    fn unknowns(&self) -> Self::Unknowns {
        vec![0.0; 2 * self.dofs() + 2]
    }
    fn dofs(&self) -> usize {
        2 * self.elements
    }
    fn length(&self) -> f64 {
        self.length
    }
    fn mass(&self) -> f64 {
        self.total_mass
    }
    fn first_moment(&self) -> f64 {
        self.first_moment
    }
    fn rigid_inertia(&self) -> f64 {
        self.rigid_inertia
    }
    fn rigid_coupling(&self) -> &[f64] {
        &self.rigid_coupling
    }
    fn translation_coupling(&self) -> &[f64] {
        &self.translation_coupling
    }
    fn unit_load(&self) -> &[f64] {
        &self.unit_load
    }

    fn internal_force(&self, u: &[f64], v: &[f64], out: &mut [f64]) {
        // K u + b K v + U D U^T v = K (u + b v) + U D U^T v, one banded product.
        let b = self.stiffness_damping;
        self.stiffness.mul_vec_combined(u, v, b, out);
        if self.modal_u.is_empty() {
            return;
        }
        let utv = rows_dot(&self.u_rows, v);
        let c: [f64; DAMPED_MODES] = std::array::from_fn(|k| self.d_padded[k] * utv[k]);
        for (o, r) in out.iter_mut().zip(&self.u_rows) {
            *o += r[0] * c[0] + r[1] * c[1] + r[2] * c[2];
        }
    }

    fn internal_force_pair(&self, u: [&[f64]; 2], v: [&[f64]; 2], out: [&mut [f64]; 2]) {
        let [o0, o1] = out;
        self.stiffness
            .mul_vec_combined_pair(u, v, self.stiffness_damping, [&mut *o0, &mut *o1]);
        if self.modal_u.is_empty() {
            return;
        }
        for (o, v) in [(o0, v[0]), (o1, v[1])] {
            let utv = rows_dot(&self.u_rows, v);
            let c: [f64; DAMPED_MODES] = std::array::from_fn(|k| self.d_padded[k] * utv[k]);
            for (oi, r) in o.iter_mut().zip(&self.u_rows) {
                *oi += r[0] * c[0] + r[1] * c[1] + r[2] * c[2];
            }
        }
    }

    fn mul_mass(&self, x: &[f64], out: &mut [f64]) {
        self.mass.mul_vec(x, out);
    }
    fn mul_stiffness(&self, x: &[f64], out: &mut [f64]) {
        self.stiffness.mul_vec(x, out);
    }

    fn prepare_step(
        &mut self,
        slot: StepSlot,
        h: f64,
        beta: f64,
        gamma: f64,
    ) -> Result<(), FemError> {
        let band = self.mass.combine(
            1.0,
            &self.stiffness,
            gamma * h * self.stiffness_damping + beta * h * h,
        );
        let banded = band.factor().map_err(|e| FemError::NotPositiveDefinite {
            matrix: FemMatrix::Newmark,
            pivot: e.row,
        })?;
        let z: Vec<Vec<f64>> = self
            .modal_u
            .iter()
            .map(|u| {
                let mut z = u.clone();
                banded.solve_in_place(&mut z);
                z
            })
            .collect();
        let m = z.len();
        // W = (I + E U^T Z)^-1 E with E = gamma h diag(d).
        let e = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
            m,
            self.modal_d.iter().map(|d| gamma * h * d),
        ));
        let mut utz = DMatrix::<f64>::zeros(m, m);
        for i in 0..m {
            for j in 0..m {
                utz[(i, j)] = dot(&self.modal_u[i], &z[j]);
            }
        }
        let cap = DMatrix::<f64>::identity(m, m) + &e * utz;
        let w = cap.try_inverse().ok_or(FemError::SingularModalDamping)? * e;
        let n = self.dofs();
        let z_rows = (0..n)
            .map(|i| std::array::from_fn(|k| z.get(k).map_or(0.0, |zk| zk[i])))
            .collect();
        let w = std::array::from_fn(|j| {
            std::array::from_fn(|i| if i < m && j < m { w[(j, i)] } else { 0.0 })
        });
        self.steps[slot as usize] = Some(StepMatrix {
            banded,
            z_rows,
            w,
            modal: m > 0,
        });
        Ok(())
    }

    fn solve(&self, slot: StepSlot, rhs: &mut [f64]) {
        let step = self.steps[slot as usize]
            .as_ref()
            .expect("prepare_step was called for this slot");
        step.banded.solve_in_place(rhs);
        self.modal_correction(step, rhs);
    }

    fn solve_pair(&self, slot: StepSlot, a: &mut [f64], b: &mut [f64]) {
        let step = self.steps[slot as usize]
            .as_ref()
            .expect("prepare_step was called for this slot");
        step.banded.solve_pair_in_place(a, b);
        self.modal_correction_pair(step, a, b);
    }

    fn foreshortening(&self, qy: &[f64], qz: &[f64]) -> f64 {
        0.5 * self.geometric.quadratic_form_pair(qy, qz)
    }

    fn solve_mass(&self, rhs: &mut [f64]) {
        self.mass_factor.solve_in_place(rhs);
    }

    fn solve_static(&self, rhs: &mut [f64]) {
        self.stiffness_factor.solve_in_place(rhs);
    }

    fn interpolate(&self, s: f64) -> Interpolation {
        let le = self.element_length;
        // (A float-to-int cast truncates, which is floor for s >= 0, without a libm call.)
        let e = ((s.max(0.0) / le) as usize).min(self.elements - 1);
        let xi = ((s - e as f64 * le) / le).clamp(0.0, 1.0);
        let (value, slope) = hermite(xi, le);
        if e == 0 {
            Interpolation {
                dofs: [0, 1, 0, 0],
                value: [value[2], value[3], 0.0, 0.0],
                slope: [slope[2], slope[3], 0.0, 0.0],
                count: 2,
            }
        } else {
            let d = 2 * (e - 1);
            Interpolation {
                dofs: [d, d + 1, d + 2, d + 3],
                value,
                slope,
                count: 4,
            }
        }
    }

    fn at_bound(&self, i: usize, q: &[f64]) -> (f64, f64) {
        // Bounds are the nodes: their coordinates are the deflection and slope themselves.
        if i == 0 {
            (0.0, 0.0)
        } else {
            (q[2 * (i - 1)], q[2 * (i - 1) + 1])
        }
    }

    fn segment_bounds(&self) -> &[f64] {
        &self.segment_bounds
    }

    fn natural_frequencies(&self) -> &[f64] {
        &self.frequencies
    }
}

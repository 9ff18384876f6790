"""A straightforward SciPy implementation of the twin's finite-element beam, the baseline of
``bench twin``: the same Hermite elements, consistent mass, damping rule and Newmark average
acceleration, both bending planes, driven by an imposed base rotation, with a banded solve at
every step. No contact, no motors, no sensors: it does strictly less than the engine.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy import linalg

import antenna

FloatArray = npt.NDArray[np.float64]


class ScipyBeam:
    """The twin's finite-element beam, written with NumPy and SciPy: both bending planes of a
    cantilever driven by its base's rotation, stepped by Newmark's average acceleration.

    Hermite elements with consistent mass, clamped at the base; damping with the exact ratios
    on modes 1-3 and stiffness-proportional above (matched at mode 3); each step solves the
    banded step matrix, the modal damping's rank-3 term by the Woodbury identity.

    Parameters
    ----------
    length_m : float
        The beam's length (m).
    density_kg_per_m : float
        Its mass per unit length (kg/m).
    flexural_rigidity : float
        Its flexural rigidity EI (N m^2).
    elements : int
        How many elements the beam is divided into.
    damping_ratios : tuple of float
        The damping ratios of modes 1, 2 and 3.
    gravity_m_s2 : float
        The gravity's acceleration (m/s^2), loading the attitude plane.
    h : float
        The time step (s).
    """

    def __init__(
        self,
        length_m: float,
        density_kg_per_m: float,
        flexural_rigidity: float,
        elements: int,
        damping_ratios: tuple[float, float, float],
        gravity_m_s2: float,
        h: float,
    ) -> None:
        n = 2 * elements
        le = length_m / elements
        ei, rho = flexural_rigidity, density_kg_per_m
        k = (
            ei
            / le**3
            * np.array(
                [
                    [12, 6 * le, -12, 6 * le],
                    [6 * le, 4 * le**2, -6 * le, 2 * le**2],
                    [-12, -6 * le, 12, -6 * le],
                    [6 * le, 2 * le**2, -6 * le, 4 * le**2],
                ]
            )
        )
        m = (
            rho
            * le
            / 420
            * np.array(
                [
                    [156, 22 * le, 54, -13 * le],
                    [22 * le, 4 * le**2, 13 * le, -3 * le**2],
                    [54, 13 * le, 156, -22 * le],
                    [-13 * le, -3 * le**2, -22 * le, 4 * le**2],
                ]
            )
        )
        load = np.array([le / 2, le**2 / 12, le / 2, -(le**2) / 12])
        big_m = np.zeros((n + 2, n + 2))
        big_k = np.zeros((n + 2, n + 2))
        f = np.zeros(n + 2)
        for e in range(elements):
            sl = slice(2 * e, 2 * e + 4)
            big_m[sl, sl] += m
            big_k[sl, sl] += k
            f[sl] += load
        x = np.repeat(np.arange(elements + 1) * le, 2)
        rigid = np.where(np.arange(n + 2) % 2 == 0, x, 1.0)
        self.mr = (big_m @ rigid)[2:]
        self.m = big_m[2:, 2:]
        self.k = big_k[2:, 2:]
        self.unit_load = f[2:]
        # Damping: exact ratios on modes 1-3, stiffness-proportional above (matched at mode 3).
        w2, phi = linalg.eigh(self.k, self.m, subset_by_index=[0, 2])
        w = np.sqrt(w2)
        b = 2 * damping_ratios[2] / w[2]
        d = 2 * np.array(damping_ratios) * w - b * w**2
        self.u = self.m @ phi
        self.d = d
        self.b = b
        self.h = h
        self.gravity = gravity_m_s2 * rho
        # The step matrix M + h/2 C + h^2/4 K is dense because of the modal term: factor its
        # banded part and carry the rank-3 term by the Woodbury identity, as the engine does.
        band = self.m + (0.5 * h * b + 0.25 * h * h) * self.k
        self.band = self._to_banded(band, 3)
        self.band_factor = linalg.cholesky_banded(self.band, lower=True)
        z = linalg.cho_solve_banded((self.band_factor, True), self.u)
        scaled_d = 0.5 * h * np.diag(d)
        self.z = z
        self.w = np.linalg.solve(np.eye(3) + scaled_d @ self.u.T @ z, scaled_d)
        self.k_banded = self._to_banded(self.k, 3)
        self.n = n

    @classmethod
    def from_config(cls, config: antenna.Config, gravity_m_s2: float | None = None) -> ScipyBeam:
        """The beam of an engine configuration (elements, damping, tick), optionally with another
        gravity.

        Parameters
        ----------
        config : antenna.Config
            The antenna: its ``beam`` (length, density, Young's modulus, second moment, modal
            damping ratios) and ``simulation`` (elements, gravity, tick) sections.
        gravity_m_s2 : float, optional
            The gravity's acceleration (m/s^2); the configuration's when None.

        Returns
        -------
        ScipyBeam
            The beam, with the configuration's tick as its time step.
        """
        c = config.to_dict()
        beam, sim = c["beam"], c["simulation"]
        return cls(
            beam["length_m"],
            beam["density_kg_per_m"],
            beam["young_modulus_pa"] * beam["second_moment_m4"],
            sim["elements"],
            tuple(beam["damping"]["mode_damping_ratios"]),
            sim["gravity_m_s2"] if gravity_m_s2 is None else gravity_m_s2,
            sim["tick_s"],
        )

    @staticmethod
    def _to_banded(a: FloatArray, bw: int) -> FloatArray:
        n = a.shape[0]
        out = np.zeros((bw + 1, n))
        for d in range(bw + 1):
            out[d, : n - d] = np.diag(a, -d)
        return out

    def _banded_mul(self, ab: FloatArray, x: FloatArray) -> FloatArray:
        y: FloatArray = ab[0] * x
        for d in range(1, ab.shape[0]):
            y[d:] += ab[d, : len(x) - d] * x[:-d]
            y[:-d] += ab[d, : len(x) - d] * x[d:]
        return y

    def _solve(self, r: FloatArray) -> FloatArray:
        y = linalg.cho_solve_banded((self.band_factor, True), r)
        return np.asarray(y - self.z @ (self.w @ (self.u.T @ y)), dtype=np.float64)

    def run(self, alpha: FloatArray, theta2: FloatArray) -> FloatArray:
        """Integrate both planes for the base accelerations ``alpha`` (ticks, 2) with the attitude
        angles ``theta2`` (for gravity); returns the tip deflections (ticks, 2).

        The beam starts undeformed and at rest, one step per tick.

        Parameters
        ----------
        alpha : numpy.ndarray
            The base's angular accelerations (rad/s^2), shape (ticks, 2): column 0 drives the
            azimuthal plane, column 1 the attitude plane.
        theta2 : numpy.ndarray
            The attitude angles (rad), shape (ticks,): gravity loads the attitude plane with
            its cosine.

        Returns
        -------
        numpy.ndarray
            The tip's deflection from the rigid beam (m), in the azimuthal and the attitude
            plane, shape (ticks, 2).
        """
        h = self.h
        q = np.zeros((2, self.n))
        qd = np.zeros((2, self.n))
        qdd = np.zeros((2, self.n))
        tips = np.empty((len(alpha), 2))
        for i in range(len(alpha)):
            for p in range(2):
                u = q[p] + h * qd[p] + 0.25 * h * h * qdd[p]
                v = qd[p] + 0.5 * h * qdd[p]
                internal = self._banded_mul(self.k_banded, u + self.b * v) + self.u @ (self.d * (self.u.T @ v))
                load = -self.gravity * np.cos(theta2[i]) * self.unit_load if p == 1 else np.zeros(self.n)
                a = self._solve(load - self.mr * alpha[i, p] - internal)
                q[p] = u + 0.25 * h * h * a
                qd[p] = v + 0.5 * h * a
                qdd[p] = a
                tips[i, p] = q[p, -2]
        return tips

//! The zone's lumped resistance-capacitance network, after the 5R1C model of ISO 13790:2008 §C,
//! with a heat capacity on the air node as well as on the mass node.
//!
//! Nodes: air θ_a (capacity C_a), central surface θ_s (no capacity) and mass θ_m (capacity C_m).
//! Conductances, W/K: H_ve air–outdoor (infiltration), H_w surface–outdoor (windows, §12.2.2),
//! H_is air–surface (eq. C.3, 3.45·A_t unless the building sets h_is), H_ms surface–mass
//! (eq. C.4, 9.1·A_m), H_em mass–outdoor (eq. C.5, the opaque envelope less H_ms in series).
//! Heat inputs, W: Φ_ia to the air (half the internal gains and the HVAC), Φ_st to the surface
//! and Φ_m to the mass (eqs. C.1–C.3).
//!
//! The surface node is algebraic, so eliminating it leaves a linear system with two states,
//! x = (θ_a, θ_m): C·dx/dt = −K·x + B·u, u = (θ_e, Φ_ia, Φ_st, Φ_m). It is integrated exactly over a
//! step of constant inputs: x(Δ) = e^{AΔ}·x(0) + A⁻¹(e^{AΔ} − I)·B·u with A = −C⁻¹K, which is
//! unconditionally stable and needs no sub-steps for accuracy.

use serde::{Deserialize, Serialize};

use crate::building::BuildingConfig;

/// Density of air used to size capacities and flows, kg/m³.
pub const AIR_DENSITY_KG_M3: f64 = 1.2;
/// Specific heat of air, J/(kg·K).
pub const AIR_CP_J_KG_K: f64 = 1_005.0;

/// Heat-transfer coefficients of the network, W/K, and node capacities, J/K.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Network {
    /// Air to outdoor, by infiltration.
    pub h_ve: f64,
    /// Surface to outdoor, through the windows.
    pub h_w: f64,
    /// Air to surface.
    pub h_is: f64,
    /// Surface to mass.
    pub h_ms: f64,
    /// Mass to outdoor, through the opaque envelope.
    pub h_em: f64,
    /// Capacity of the air node.
    pub c_air: f64,
    /// Capacity of the mass node.
    pub c_mass: f64,
    /// Share of solar and half the internal gains that reach the mass node (eq. C.2).
    pub mass_share: f64,
    /// Share that reaches the surface node (eq. C.3).
    pub surface_share: f64,
}

impl Network {
    /// Derives the network from a building description.
    pub fn from_building(b: &BuildingConfig) -> Self {
        let floor = b.geometry.floor_area_m2;
        // ISO 13790 §7.2.2.2: the area of all surfaces facing the zone is 4.5 times the floor area.
        let a_t = 4.5 * floor;
        let a_m = b.thermal_mass.effective_mass_area_factor * floor;
        let h_is = b.thermal_mass.surface_coefficient() * a_t;
        let h_ms = 9.1 * a_m;
        let h_w: f64 = b.windows.iter().map(|w| w.u_w_m2k * w.area_m2).sum();
        let h_op: f64 = b.walls.iter().map(|w| w.u_w_m2k * w.area_m2).sum::<f64>()
            + b.roof.as_ref().map_or(0.0, |r| r.u_w_m2k * r.area_m2);
        // Eq. C.5: the opaque conductance in series with H_ms. With no opaque envelope the mass is
        // connected to the outdoors only through the surface node.
        let h_em = if h_op > 0.0 {
            1.0 / (1.0 / h_op - 1.0 / h_ms)
        } else {
            0.0
        };
        let h_ve =
            AIR_DENSITY_KG_M3 * AIR_CP_J_KG_K * b.infiltration.air_changes_per_h * b.volume_m3() / 3600.0;
        let c_air =
            b.thermal_mass.air_capacity_multiplier * AIR_DENSITY_KG_M3 * AIR_CP_J_KG_K * b.volume_m3();
        let c_mass = b.thermal_mass.heat_capacity_j_m2k * floor;
        let mass_share = b.thermal_mass.radiant_mass_share.unwrap_or(a_m / a_t);
        let surface_share = 1.0 - mass_share - h_w / (9.1 * a_t);
        Self {
            h_ve,
            h_w,
            h_is,
            h_ms,
            h_em,
            c_air,
            c_mass,
            mass_share,
            surface_share,
        }
    }

    /// Sum of the conductances that meet at the surface node.
    fn h_surface(&self) -> f64 {
        self.h_is + self.h_w + self.h_ms
    }

    /// Temperature of the central surface node from the states and inputs (its heat balance:
    /// H_is(θ_a − θ_s) + H_w(θ_e − θ_s) + H_ms(θ_m − θ_s) + Φ_st = 0).
    pub fn surface_temperature(&self, theta_air: f64, theta_mass: f64, theta_out: f64, phi_st: f64) -> f64 {
        (self.h_is * theta_air + self.h_w * theta_out + self.h_ms * theta_mass + phi_st) / self.h_surface()
    }

    /// The system matrices: dx/dt = A·x + B·u.
    fn continuous(&self) -> ([[f64; 2]; 2], [[f64; 4]; 2]) {
        let s = self.h_surface();
        let (ca, cm) = (self.c_air, self.c_mass);
        let a = [
            [
                -(self.h_ve + self.h_is * (self.h_w + self.h_ms) / s) / ca,
                self.h_is * self.h_ms / s / ca,
            ],
            [
                self.h_ms * self.h_is / s / cm,
                -(self.h_em + self.h_ms * (self.h_is + self.h_w) / s) / cm,
            ],
        ];
        let b = [
            [
                (self.h_ve + self.h_is * self.h_w / s) / ca,
                1.0 / ca,
                self.h_is / s / ca,
                0.0,
            ],
            [
                (self.h_em + self.h_ms * self.h_w / s) / cm,
                0.0,
                self.h_ms / s / cm,
                1.0 / cm,
            ],
        ];
        (a, b)
    }

    /// The exact discretization of the network for steps of `dt_s` seconds.
    pub fn discretize(&self, dt_s: f64) -> Discrete {
        let (a, b) = self.continuous();
        let phi = expm_2x2(a, dt_s);
        let a_inv = inverse_2x2(a);
        // Γ = A⁻¹ (Φ − I) B.
        let phi_minus_i = [[phi[0][0] - 1.0, phi[0][1]], [phi[1][0], phi[1][1] - 1.0]];
        let m = matmul_2x2(a_inv, phi_minus_i);
        let mut gamma = [[0.0; 4]; 2];
        for (r, row) in gamma.iter_mut().enumerate() {
            for (c, g) in row.iter_mut().enumerate() {
                *g = m[r][0] * b[0][c] + m[r][1] * b[1][c];
            }
        }
        Discrete {
            dt_s,
            phi,
            gamma,
            a_inv,
            b,
        }
    }
}

/// Heat stored in and flowing into the air and mass nodes over a slot, kJ. For each node the
/// stored heat equals the net inflow (the first law); [`EnergyBalance::max_residual_kj`] is the
/// numerical error.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EnergyBalance {
    /// C_a·Δθ_a.
    pub air_stored_kj: f64,
    /// ∫ net heat flow into the air node dt.
    pub air_inflow_kj: f64,
    /// C_m·Δθ_m.
    pub mass_stored_kj: f64,
    /// ∫ net heat flow into the mass node dt.
    pub mass_inflow_kj: f64,
}

impl EnergyBalance {
    /// The larger of the two nodes' |stored − inflow|, kJ.
    pub fn max_residual_kj(&self) -> f64 {
        (self.air_stored_kj - self.air_inflow_kj)
            .abs()
            .max((self.mass_stored_kj - self.mass_inflow_kj).abs())
    }
}

/// The network discretized for one step length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Discrete {
    /// Step length, s.
    pub dt_s: f64,
    /// State transition e^{AΔ}.
    pub phi: [[f64; 2]; 2],
    /// Input matrix A⁻¹(e^{AΔ} − I)B.
    pub gamma: [[f64; 4]; 2],
    a_inv: [[f64; 2]; 2],
    b: [[f64; 4]; 2],
}

impl Discrete {
    /// The states after one step with constant inputs `u = (θ_e, Φ_ia, Φ_st, Φ_m)`.
    pub fn step(&self, x: [f64; 2], u: [f64; 4]) -> [f64; 2] {
        let mut next = [0.0; 2];
        for (r, n) in next.iter_mut().enumerate() {
            *n = self.phi[r][0] * x[0] + self.phi[r][1] * x[1] + dot4(self.gamma[r], u);
        }
        next
    }

    /// End-of-step air temperature without the air input Φ_ia, and its gain per watt of Φ_ia:
    /// the air temperature at the end of the step is `free + gain·Φ_ia`.
    pub fn air_response(&self, x: [f64; 2], u_without_air_input: [f64; 4]) -> (f64, f64) {
        let free = self.phi[0][0] * x[0] + self.phi[0][1] * x[1] + dot4(self.gamma[0], u_without_air_input);
        (free, self.gamma[0][1])
    }

    /// Time-mean states over a step from its start `x0` to its end `x1` under inputs `u`:
    /// integrating dx/dt = Ax + Bu gives x1 − x0 = A·∫x dt + B·u·Δ.
    pub fn mean_state(&self, x0: [f64; 2], x1: [f64; 2], u: [f64; 4]) -> [f64; 2] {
        let bu = [dot4(self.b[0], u), dot4(self.b[1], u)];
        let rhs = [
            (x1[0] - x0[0]) / self.dt_s - bu[0],
            (x1[1] - x0[1]) / self.dt_s - bu[1],
        ];
        [
            self.a_inv[0][0] * rhs[0] + self.a_inv[0][1] * rhs[1],
            self.a_inv[1][0] * rhs[0] + self.a_inv[1][1] * rhs[1],
        ]
    }
}

fn dot4(a: [f64; 4], b: [f64; 4]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

fn matmul_2x2(a: [[f64; 2]; 2], b: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    [
        [
            a[0][0] * b[0][0] + a[0][1] * b[1][0],
            a[0][0] * b[0][1] + a[0][1] * b[1][1],
        ],
        [
            a[1][0] * b[0][0] + a[1][1] * b[1][0],
            a[1][0] * b[0][1] + a[1][1] * b[1][1],
        ],
    ]
}

fn inverse_2x2(a: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    [[a[1][1] / det, -a[0][1] / det], [-a[1][0] / det, a[0][0] / det]]
}

/// e^{At} of a 2×2 matrix with real eigenvalues (an RC network's are real and negative), by the
/// Sylvester formula e^{At} = [(λ₁e^{λ₂t} − λ₂e^{λ₁t})·I + (e^{λ₁t} − e^{λ₂t})·A] / (λ₁ − λ₂).
pub fn expm_2x2(a: [[f64; 2]; 2], t: f64) -> [[f64; 2]; 2] {
    let trace = a[0][0] + a[1][1];
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let disc = (trace * trace / 4.0 - det).max(0.0).sqrt();
    let (l1, l2) = (trace / 2.0 + disc, trace / 2.0 - disc);
    let (e1, e2) = ((l1 * t).exp(), (l2 * t).exp());
    let (p, q) = if (l1 - l2).abs() > 1e-12 * l1.abs().max(l2.abs()).max(1e-300) {
        ((l1 * e2 - l2 * e1) / (l1 - l2), (e1 - e2) / (l1 - l2))
    } else {
        // Repeated eigenvalue: the limit e^{λt}[(1 − λt)I + tA].
        (e1 * (1.0 - l1 * t), e1 * t)
    };
    [[p + q * a[0][0], q * a[0][1]], [q * a[1][0], p + q * a[1][1]]]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integrates the continuous system with classical Runge-Kutta at a fine step.
    fn rk4(net: &Network, x0: [f64; 2], u: [f64; 4], dt_s: f64, n: usize) -> [f64; 2] {
        let (a, b) = net.continuous();
        let f = |x: [f64; 2]| {
            [
                a[0][0] * x[0] + a[0][1] * x[1] + dot4(b[0], u),
                a[1][0] * x[0] + a[1][1] * x[1] + dot4(b[1], u),
            ]
        };
        let h = dt_s / n as f64;
        let mut x = x0;
        for _ in 0..n {
            let k1 = f(x);
            let k2 = f([x[0] + h / 2.0 * k1[0], x[1] + h / 2.0 * k1[1]]);
            let k3 = f([x[0] + h / 2.0 * k2[0], x[1] + h / 2.0 * k2[1]]);
            let k4 = f([x[0] + h * k3[0], x[1] + h * k3[1]]);
            for i in 0..2 {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        x
    }

    #[test]
    fn exact_step_matches_a_fine_runge_kutta_integration() {
        let net = Network::from_building(&BuildingConfig::paper_lab());
        let disc = net.discretize(1800.0);
        let x0 = [24.0, 27.0];
        let u = [31.0, -12_000.0, 1_500.0, 2_000.0];
        let exact = disc.step(x0, u);
        let reference = rk4(&net, x0, u, 1800.0, 20_000);
        assert!(
            (exact[0] - reference[0]).abs() < 1e-6,
            "{exact:?} vs {reference:?}"
        );
        assert!(
            (exact[1] - reference[1]).abs() < 1e-6,
            "{exact:?} vs {reference:?}"
        );
    }

    #[test]
    fn the_radiant_gains_split_as_iso_13790_or_as_the_building_says() {
        let lab = BuildingConfig::paper_lab();
        let iso = Network::from_building(&lab);
        let a_t = 4.5 * lab.geometry.floor_area_m2;
        let a_m = lab.thermal_mass.effective_mass_area_factor * lab.geometry.floor_area_m2;
        assert!((iso.mass_share - a_m / a_t).abs() < 1e-12);
        let lost = lab.window_radiant_share();
        assert!((iso.mass_share + iso.surface_share + lost - 1.0).abs() < 1e-12);
        let mut heavy = lab.clone();
        heavy.thermal_mass.radiant_mass_share = Some(0.8);
        let net = Network::from_building(&heavy);
        assert_eq!(net.mass_share, 0.8);
        assert!((net.surface_share - (0.2 - lost)).abs() < 1e-12);
        // The coupling to the mass stays the effective mass area's.
        assert_eq!(net.h_ms, iso.h_ms);
    }

    #[test]
    fn a_weaker_air_surface_coefficient_parts_the_surfaces_from_the_air() {
        let lab = BuildingConfig::paper_lab();
        let a_t = 4.5 * lab.geometry.floor_area_m2;
        let iso = Network::from_building(&lab);
        assert!((iso.h_is - 3.45 * a_t).abs() < 1e-9);
        let mut still = lab.clone();
        still.thermal_mass.surface_coefficient_w_m2k = Some(1.5);
        let net = Network::from_building(&still);
        assert!((net.h_is - 1.5 * a_t).abs() < 1e-9);
        // Air at 24 °C, mass at 25 °C, 30 °C outdoors and 2 kW on the surfaces.
        let (air, mass, out, phi_st) = (24.0, 25.0, 30.0, 2_000.0);
        let (warm, cool) = (
            net.surface_temperature(air, mass, out, phi_st),
            iso.surface_temperature(air, mass, out, phi_st),
        );
        assert!(warm > cool && cool > air, "{warm} {cool}");
    }

    #[test]
    fn two_half_steps_equal_one_whole_step() {
        let net = Network::from_building(&BuildingConfig::paper_lab());
        let (half, whole) = (net.discretize(900.0), net.discretize(1800.0));
        let x0 = [26.0, 28.0];
        let u = [30.0, 4_000.0, 800.0, 900.0];
        let twice = half.step(half.step(x0, u), u);
        let once = whole.step(x0, u);
        assert!((twice[0] - once[0]).abs() < 1e-9 && (twice[1] - once[1]).abs() < 1e-9);
    }

    #[test]
    fn without_inputs_the_zone_settles_at_the_outdoor_temperature() {
        let net = Network::from_building(&BuildingConfig::paper_lab());
        let month = net.discretize(30.0 * 24.0 * 3600.0);
        let x = month.step([20.0, 20.0], [30.0, 0.0, 0.0, 0.0]);
        assert!((x[0] - 30.0).abs() < 1e-3 && (x[1] - 30.0).abs() < 1e-3, "{x:?}");
    }

    #[test]
    fn matrix_exponential_of_a_diagonal_matrix() {
        let e = expm_2x2([[-1.0, 0.0], [0.0, -2.0]], 0.5);
        assert!((e[0][0] - (-0.5f64).exp()).abs() < 1e-12);
        assert!((e[1][1] - (-1.0f64).exp()).abs() < 1e-12);
        assert!(e[0][1].abs() < 1e-15 && e[1][0].abs() < 1e-15);
        let repeated = expm_2x2([[-1.0, 0.0], [0.0, -1.0]], 2.0);
        assert!((repeated[0][0] - (-2.0f64).exp()).abs() < 1e-12);
    }
}

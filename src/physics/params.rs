//! Physical parameters of the arm and the motor (paper, Table 1), in SI units.

use serde::{Deserialize, Serialize};

use crate::error::{require_fraction, require_in_range, Error, Result};

/// The flexible link: a uniform Euler-Bernoulli beam, with an optional tip payload.
///
/// Defaults are Table 1 of the paper. The payload and the internal damping are off by default,
/// as in the paper.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmParams {
    /// Length L, m.
    pub length: f64,
    /// Density rho, kg/m^3.
    pub density: f64,
    /// Young's modulus E, Pa.
    pub youngs_modulus: f64,
    /// Second moment of area I_z, m^4.
    pub area_moment: f64,
    /// Cross-section area A, m^2 (20 mm x 1 mm in Table 1).
    pub section_area: f64,
    /// Tip payload mass at x = L, kg.
    pub payload_mass: f64,
    /// Rotary inertia of the payload about its own centre, kg m^2.
    pub payload_inertia: f64,
    /// Internal (Kelvin-Voigt) damping coefficient kappa_e of eq. 8, s. Adds kappa_e K to the
    /// damping of the flexible coordinates.
    pub internal_damping: f64,
}

impl Default for ArmParams {
    fn default() -> Self {
        Self {
            length: 0.419,
            density: 7756.0,
            youngs_modulus: 193e9,
            area_moment: 1.67e-12,
            section_area: 20e-3 * 1e-3,
            payload_mass: 0.0,
            payload_inertia: 0.0,
            internal_damping: 0.0,
        }
    }
}

impl ArmParams {
    /// Mass per unit length rho A, kg/m.
    pub fn linear_density(&self) -> f64 {
        self.density * self.section_area
    }

    /// Bending stiffness E I, N m^2.
    pub fn flexural_rigidity(&self) -> f64 {
        self.youngs_modulus * self.area_moment
    }

    /// Inertia of the undeformed beam about the hub, rho A L^3 / 3, kg m^2.
    pub fn beam_inertia(&self) -> f64 {
        self.linear_density() * self.length.powi(3) / 3.0
    }

    /// Checks every field; `prefix` is the dotted path used in messages (e.g. `arm`).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        // Ranges wide enough for any arm from a micro-machined beam to a crane boom, narrow
        // enough that L^4, E I / (rho A L^4) and the mass matrix stay finite.
        let range = |key: &str, v: f64, lo: f64, hi: f64, unit: &str| {
            require_in_range(&format!("{prefix}.{key}"), v, lo, hi, unit)
        };
        range("length", self.length, 1e-4, 1e3, "m")?;
        range("density", self.density, 1e-6, 1e8, "kg/m^3")?;
        range("youngs_modulus", self.youngs_modulus, 1.0, 1e20, "Pa")?;
        range("area_moment", self.area_moment, 1e-24, 1.0, "m^4")?;
        range("section_area", self.section_area, 1e-12, 1.0, "m^2")?;
        range("payload_mass", self.payload_mass, 0.0, 1e6, "kg")?;
        range("payload_inertia", self.payload_inertia, 0.0, 1e6, "kg m^2")?;
        range("internal_damping", self.internal_damping, 0.0, 1e3, "s")?;
        Ok(())
    }
}

/// The geared DC servomotor of eq. 10 (a Quanser SRV02-like rig).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotorParams {
    /// Armature resistance R_m, ohm.
    pub resistance: f64,
    /// Armature inductance L_m, H. Used only when the model keeps the current as a state.
    pub inductance: f64,
    /// Motor constant k_m, V s/rad (= N m/A).
    pub torque_constant: f64,
    /// Gear ratio k_g (motor speed / output speed).
    pub gear_ratio: f64,
    /// Motor efficiency eta_m.
    pub motor_efficiency: f64,
    /// Gearbox efficiency eta_g (printed `n_g` in eqs. 11-12).
    pub gear_efficiency: f64,
    /// Hub inertia J at the output shaft, kg m^2.
    pub inertia: f64,
    /// Viscous friction b at the output shaft, N m s/rad.
    pub damping: f64,
}

impl Default for MotorParams {
    fn default() -> Self {
        Self {
            resistance: 2.6,
            inductance: 0.18e-3,
            torque_constant: 7.68e-3,
            gear_ratio: 70.0,
            motor_efficiency: 0.69,
            gear_efficiency: 0.9,
            inertia: 2.08e-3,
            damping: 4e-3,
        }
    }
}

impl MotorParams {
    /// Voltage-to-torque gain eta_m eta_g k_m k_g / R_m of eq. 12, N m/V.
    pub fn voltage_gain(&self) -> f64 {
        self.motor_efficiency * self.gear_efficiency * self.torque_constant * self.gear_ratio
            / self.resistance
    }

    /// Total viscous damping at the hub with the back-EMF folded in (H1 of eq. 13), N m s/rad:
    /// b + eta_m eta_g k_m^2 k_g^2 / R_m.
    pub fn effective_damping(&self) -> f64 {
        self.damping
            + self.motor_efficiency
                * self.gear_efficiency
                * (self.torque_constant * self.gear_ratio).powi(2)
                / self.resistance
    }

    /// A_m of eq. 11 (rigid arm of total inertia `inertia`), rad/(V s^2).
    pub fn rigid_gain(&self, inertia: f64) -> f64 {
        self.voltage_gain() / inertia
    }

    /// omega_0m of eq. 11 (rigid arm of total inertia `inertia`), rad/s.
    pub fn rigid_pole(&self, inertia: f64) -> f64 {
        self.effective_damping() / inertia
    }

    /// Checks every field; `prefix` is the dotted path used in messages (e.g. `motor`).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        // As for the arm: (k_m k_g)^2 / R_m and the rigid pole b / J stay finite.
        let range = |key: &str, v: f64, lo: f64, hi: f64, unit: &str| {
            require_in_range(&format!("{prefix}.{key}"), v, lo, hi, unit)
        };
        range("resistance", self.resistance, 1e-6, 1e6, "ohm")?;
        range("inductance", self.inductance, 1e-9, 1e3, "H")?;
        range(
            "torque_constant",
            self.torque_constant,
            1e-6,
            1e3,
            "V s/rad",
        )?;
        range("gear_ratio", self.gear_ratio, 1e-3, 1e5, "")?;
        for (key, v) in [
            ("motor_efficiency", self.motor_efficiency),
            ("gear_efficiency", self.gear_efficiency),
        ] {
            let field = format!("{prefix}.{key}");
            require_fraction(&field, v)?;
            // The input gain scales with eta_m eta_g (eqs. 11-12): at 1e-6 the design still
            // computes, at 1e-12 its surface system is singular to double precision and at
            // 1e-200 the model is uncontrollable, refusals that could not name the key.
            if v < 1e-3 {
                return Err(Error::invalid(
                    field,
                    crate::format::written(v),
                    "must be from 0.001 to 1: the input gain scales with motor_efficiency \
                     gear_efficiency, and a product much below 1e-6 leaves the design's \
                     surface system singular to double precision",
                ));
            }
        }
        range("inertia", self.inertia, 1e-12, 1e6, "kg m^2")?;
        range("damping", self.damping, 0.0, 1e6, "N m s/rad")?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_table_1_in_si() {
        let a = ArmParams::default();
        assert_eq!(a.section_area, 2e-5);
        assert_eq!(a.length, 0.419);
        let m = MotorParams::default();
        assert_eq!(m.inductance, 1.8e-4);
        assert!(a.validate("arm").is_ok() && m.validate("motor").is_ok());
    }

    #[test]
    fn validation_names_the_field() {
        let a = ArmParams {
            length: -1.0,
            ..Default::default()
        };
        let msg = a.validate("arm").unwrap_err().to_string();
        assert!(msg.contains("arm.length") && msg.contains("-1"), "{msg}");
        let m = MotorParams {
            gear_efficiency: 1.5,
            ..Default::default()
        };
        assert!(m
            .validate("motor")
            .unwrap_err()
            .to_string()
            .contains("motor.gear_efficiency"));
    }
}

//! Desired poles of the sliding dynamics (the matrix L of eqs. 30-31, which the paper leaves
//! unspecified: docs/paper-notes.md, note 9).

use nalgebra::Complex;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::physics::Plant;

/// Default rigid-body poles (rad/s) for the reduced model.
pub const DEFAULT_RIGID: [f64; 2] = [-6.0, -7.5];

/// How the desired poles are given (`[design]` in a scenario).
///
/// Either an explicit list `poles = [[re, im], ...]`, one per state, or a shaping spec:
/// `rigid` poles (real, one per state that is not a flexible-mode pair: two for the reduced
/// model, three with the armature current), plus for each shaped flexible mode a damping ratio
/// and a frequency scale relative to that mode's open-loop natural frequency omega_i, giving the
/// pair `omega_i scale (-zeta +- i sqrt(1 - zeta^2))`.
///
/// Only the modes listed in `shaped_modes` (numbered from 1) are shaped. Every other flexible
/// mode keeps its open-loop pole pair, or, if its open-loop damping ratio is below
/// `damping_floor`, the pair of the same modulus with damping `damping_floor`. Moving a stiff
/// high mode costs gain and makes the placement sensitive (its eigenvector basis loses
/// conditioning); leaving it where it is costs nothing.
///
/// The defaults (used when `[design]` is empty) are the paper study's design:
/// `rigid = [-6, -7.5]` (plus `-R_m/L_m` for the current, which stays where it is),
/// `shaped_modes = [1, 2]` (just `[1]` for a one-mode model; `[1, ..., k]` when
/// `mode_damping` or `mode_frequency_scale` gives k entries), `mode_damping = [0.7, 0.5, 0.5, ...]`,
/// `mode_frequency_scale = [1.0, 0.25, 1.0, ...]` (entry i for the i-th shaped mode, the defaults
/// by mode number), no damping floor.
/// The second mode is slowed to a quarter of its frequency on purpose: it is the design for
/// which the paper's Fig. 4 (law 1 diverging under the matched perturbation) happens
/// (docs/paper-notes.md, note 10). `mode_frequency_scale = [1.0, 0.6]` survives the same perturbation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct PoleSpec {
    /// Explicit poles as `[re, im]` pairs; excludes the shaping keys.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub poles: Option<Vec<[f64; 2]>>,
    /// Rigid-body (and motor/current) poles, rad/s, real and negative.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rigid: Option<Vec<f64>>,
    /// Damping ratio per shaped flexible mode, in (0, 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode_damping: Option<Vec<f64>>,
    /// Frequency of each shaped closed-loop mode relative to the open-loop natural frequency, > 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode_frequency_scale: Option<Vec<f64>>,
    /// The flexible modes to shape, numbered from 1 in ascending frequency; the others keep their
    /// open-loop poles.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shaped_modes: Option<Vec<usize>>,
    /// Smallest damping ratio of an unshaped mode, in [0, 1): a mode damped less keeps its
    /// open-loop modulus with this damping (default: none, every unshaped mode stays put).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damping_floor: Option<f64>,
    /// Multiplies every pole (a quick way to make a design faster or slower; default 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale: Option<f64>,
}

fn default_damping(i: usize) -> f64 {
    if i == 0 {
        0.7
    } else {
        0.5
    }
}

fn default_frequency_scale(i: usize) -> f64 {
    if i == 1 {
        0.25
    } else {
        1.0
    }
}

impl PoleSpec {
    /// Resolves the spec into one desired pole per state of `plant`.
    pub fn resolve(&self, plant: &Plant) -> Result<Vec<Complex<f64>>> {
        let n = plant.n_states();
        let scale = self.scale.unwrap_or(1.0);
        if !(scale.is_finite() && scale > 0.0) {
            return Err(Error::invalid(
                "design.scale",
                scale,
                "must be finite and > 0",
            ));
        }
        let poles = if let Some(explicit) = &self.poles {
            if self.rigid.is_some()
                || self.mode_damping.is_some()
                || self.mode_frequency_scale.is_some()
                || self.shaped_modes.is_some()
                || self.damping_floor.is_some()
            {
                return Err(Error::invalid(
                    "design.poles",
                    "given together with rigid/mode_damping/mode_frequency_scale/shaped_modes/\
                     damping_floor",
                    "give either an explicit pole list or a shaping spec, not both",
                ));
            }
            if explicit.len() != n {
                return Err(Error::DimensionMismatch {
                    field: "design.poles".into(),
                    expected: n,
                    found: explicit.len(),
                    why: format!("one pole per state of the {}-state model", n),
                });
            }
            explicit
                .iter()
                .map(|[re, im]| Complex::new(*re, *im))
                .collect()
        } else {
            self.shaped(plant)?
        };
        let poles: Vec<Complex<f64>> = poles.into_iter().map(|p| p * scale).collect();
        check_poles(&poles)?;
        Ok(poles)
    }

    /// The spec with every default filled in for `plant`, as `summary.json` writes it: an
    /// explicit list stays as given; a shaping spec gets its rigid poles, shaped modes (from 1),
    /// their damping and frequency scales. It resolves to the same poles as `self`.
    pub fn resolved(&self, plant: &Plant) -> Result<PoleSpec> {
        let scale = Some(self.scale.unwrap_or(1.0));
        if self.poles.is_some() {
            return Ok(PoleSpec {
                scale,
                ..self.clone()
            });
        }
        let shaped = self.shaped_modes(plant.n_modes())?;
        Ok(PoleSpec {
            poles: None,
            rigid: Some(self.rigid_or_default(plant)),
            mode_damping: Some(per_mode(
                &self.mode_damping,
                "design.mode_damping",
                &shaped,
                default_damping,
            )?),
            mode_frequency_scale: Some(per_mode(
                &self.mode_frequency_scale,
                "design.mode_frequency_scale",
                &shaped,
                default_frequency_scale,
            )?),
            shaped_modes: Some(shaped.iter().map(|m| m + 1).collect()),
            damping_floor: self.damping_floor,
            scale,
        })
    }

    fn rigid_or_default(&self, plant: &Plant) -> Vec<f64> {
        match &self.rigid {
            Some(r) => r.clone(),
            None => {
                let mut r = DEFAULT_RIGID.to_vec();
                if plant.options.inductance {
                    r.push(-plant.motor.resistance / plant.motor.inductance);
                }
                r
            }
        }
    }

    fn shaped(&self, plant: &Plant) -> Result<Vec<Complex<f64>>> {
        let nm = plant.n_modes();
        let nr = plant.n_rigid_poles();
        let rigid = self.rigid_or_default(plant);
        if rigid.len() != nr {
            return Err(Error::DimensionMismatch {
                field: "design.rigid".into(),
                expected: nr,
                found: rigid.len(),
                why: "one real pole per state that is not a flexible-mode pair".into(),
            });
        }
        for (i, r) in rigid.iter().enumerate() {
            if !(r.is_finite() && *r < 0.0) {
                return Err(Error::invalid(
                    format!("design.rigid[{i}]"),
                    r,
                    "must be finite and < 0",
                ));
            }
        }
        let shaped = self.shaped_modes(nm)?;
        let damping = per_mode(
            &self.mode_damping,
            "design.mode_damping",
            &shaped,
            default_damping,
        )?;
        let fscale = per_mode(
            &self.mode_frequency_scale,
            "design.mode_frequency_scale",
            &shaped,
            default_frequency_scale,
        )?;
        let floor = self.damping_floor.unwrap_or(0.0);
        if !(floor.is_finite() && (0.0..1.0).contains(&floor)) {
            return Err(Error::invalid(
                "design.damping_floor",
                floor,
                "must be in [0, 1)",
            ));
        }
        let w = plant.natural_frequencies();
        let open = open_loop_pairs(plant);
        let mut poles: Vec<Complex<f64>> = rigid.iter().map(|r| Complex::new(*r, 0.0)).collect();
        for mode in 0..nm {
            let Some(k) = shaped.iter().position(|&m| m == mode) else {
                let Some(&p) = open.get(mode).filter(|_| open.len() == nm) else {
                    return Err(Error::invalid(
                        "design.shaped_modes",
                        format!("{:?}", shaped.iter().map(|m| m + 1).collect::<Vec<_>>()),
                        format!(
                            "the open-loop model has {} oscillating pole pairs for its {nm} \
                             modes, so mode {} has no open-loop pair to keep: shape it",
                            open.len(),
                            mode + 1
                        ),
                    ));
                };
                let p = if -p.re / p.norm() < floor {
                    let wn = p.norm();
                    Complex::new(-floor * wn, wn * (1.0 - floor * floor).sqrt())
                } else {
                    p
                };
                poles.push(p);
                poles.push(p.conj());
                continue;
            };
            let (i, z) = (k, damping[k]);
            if !(z.is_finite() && z > 0.0 && z < 1.0) {
                return Err(Error::invalid(
                    format!("design.mode_damping[{i}]"),
                    z,
                    "must be in (0, 1)",
                ));
            }
            let s = fscale[i];
            if !(s.is_finite() && s > 0.0) {
                return Err(Error::invalid(
                    format!("design.mode_frequency_scale[{i}]"),
                    s,
                    "must be finite and > 0",
                ));
            }
            let wn = w.get(mode).copied().unwrap_or(0.0) * s;
            if wn.is_nan() || wn <= 0.0 {
                return Err(Error::invalid(
                    format!("design.mode_frequency_scale[{i}]"),
                    s,
                    format!(
                        "mode {} has no positive open-loop frequency to scale",
                        mode + 1
                    ),
                ));
            }
            let wd = wn * (1.0 - z * z).sqrt();
            poles.push(Complex::new(-z * wn, wd));
            poles.push(Complex::new(-z * wn, -wd));
        }
        Ok(poles)
    }
}

impl PoleSpec {
    /// The shaped modes, 0-based, validated against the model's `nm` modes.
    fn shaped_modes(&self, nm: usize) -> Result<Vec<usize>> {
        let listed = |v: &Option<Vec<f64>>| v.as_ref().map(Vec::len);
        match &self.shaped_modes {
            Some(list) => {
                let mut out: Vec<usize> = Vec::with_capacity(list.len());
                for (i, &m) in list.iter().enumerate() {
                    if !(1..=nm).contains(&m) {
                        return Err(Error::invalid(
                            format!("design.shaped_modes[{i}]"),
                            m,
                            format!("must be a mode number from 1 to {nm} (the model's modes)"),
                        ));
                    }
                    if out.contains(&(m - 1)) {
                        return Err(Error::invalid(
                            format!("design.shaped_modes[{i}]"),
                            m,
                            "each mode may be listed once",
                        ));
                    }
                    out.push(m - 1);
                }
                Ok(out)
            }
            None => {
                let count = match (
                    listed(&self.mode_damping),
                    listed(&self.mode_frequency_scale),
                ) {
                    (Some(d), Some(f)) if d != f => {
                        return Err(Error::DimensionMismatch {
                            field: "design.mode_frequency_scale".into(),
                            expected: d,
                            found: f,
                            why: "one entry per shaped mode, as many as design.mode_damping has"
                                .into(),
                        })
                    }
                    (Some(d), _) => d,
                    (None, Some(f)) => f,
                    (None, None) => nm.min(2),
                };
                if count > nm {
                    let field = if self.mode_damping.is_some() {
                        "design.mode_damping"
                    } else {
                        "design.mode_frequency_scale"
                    };
                    return Err(Error::DimensionMismatch {
                        field: field.into(),
                        expected: nm,
                        found: count,
                        why: format!(
                            "one entry per shaped mode, and the model has {nm} flexible modes"
                        ),
                    });
                }
                Ok((0..count).collect())
            }
        }
    }
}

/// The open-loop flexible poles `Re p < 0 < Im p`, ascending in modulus: mode i's pair is the
/// i-th when every mode oscillates.
fn open_loop_pairs(plant: &Plant) -> Vec<Complex<f64>> {
    let mut p: Vec<Complex<f64>> = plant.poles().into_iter().filter(|z| z.im > 0.0).collect();
    p.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    p
}

/// One value per shaped mode: the list as given (its length checked), or the defaults by mode
/// number.
fn per_mode(
    v: &Option<Vec<f64>>,
    field: &str,
    shaped: &[usize],
    default: fn(usize) -> f64,
) -> Result<Vec<f64>> {
    match v {
        Some(v) if v.len() != shaped.len() => Err(Error::DimensionMismatch {
            field: field.into(),
            expected: shaped.len(),
            found: v.len(),
            why: "one entry per shaped mode (design.shaped_modes)".into(),
        }),
        Some(v) => Ok(v.clone()),
        None => Ok(shaped.iter().map(|&m| default(m)).collect()),
    }
}

/// Refuses poles outside the open left half plane and complex poles without their conjugate.
pub fn check_poles(poles: &[Complex<f64>]) -> Result<()> {
    for (i, p) in poles.iter().enumerate() {
        if !(p.re.is_finite() && p.im.is_finite()) || p.re >= 0.0 {
            return Err(Error::invalid(
                format!("design.poles[{i}]"),
                format!("[{}, {}]", p.re, p.im),
                "poles must be finite with a negative real part (open left half plane)",
            ));
        }
        if p.im != 0.0 {
            let tol = 1e-9 * p.norm();
            let paired = poles
                .iter()
                .enumerate()
                .any(|(j, q)| j != i && (q - p.conj()).norm() <= tol);
            if !paired {
                // The list is named, not the entry: the entry without a partner need not be
                // the one that was changed (a pair whose other half was edited).
                let w = crate::format::written;
                let shown: Vec<String> = poles
                    .iter()
                    .map(|p| format!("[{}, {}]", w(p.re), w(p.im)))
                    .collect();
                return Err(Error::invalid(
                    "design.poles",
                    format!("[{}]", shown.join(", ")),
                    format!(
                        "complex poles must come in conjugate pairs: entry {i}, [{}, {}], has \
                         no partner [{}, {}]",
                        w(p.re),
                        w(p.im),
                        w(p.re),
                        w(-p.im)
                    ),
                ));
            }
        }
    }
    Ok(())
}

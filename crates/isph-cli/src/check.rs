//! Case validation (every range check, with the field's line) and the `isph check` summary.

use crate::case::{field_line, CaseError, LoadedCase};
use isph::bodies::Motion;
use isph::boundary::WallApproach;
use isph::fluid::free_surface::{FreeSurface, SurfacePressure, SurfaceSuction};
use isph::fluid::shifting::{Diffusion, Shifting};
use isph::math::Real;
use isph::pressure::projection::Projection;
use isph::pressure::source::Source;
use std::fmt::Write;

/// A number for a message: up to 6 significant digits, trailing zeros dropped, in scientific
/// notation outside [10⁻⁴, 10⁶) (`0.312` rather than `0.31200000000000006`, `2.2251e-308`
/// rather than 310 digits).
pub fn num(v: Real) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if (1e-4..1e6).contains(&a) {
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{v:.5e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        let mantissa = if mantissa.contains('.') {
            mantissa.trim_end_matches('0').trim_end_matches('.')
        } else {
            mantissa
        };
        format!("{mantissa}e{exponent}")
    }
}

/// Fewest particles allowed across a fluid region or the tank along any axis.
pub const MIN_PARTICLES_ACROSS: Real = 4.0;

/// Most packing passes a case may ask for (`particles.packing.passes`) [-]: a pass costs a tenth
/// to a fifth of a step (300 passes took 0.35 s for 1 100 fluid particles), and a fitted body
/// needs a few hundred (docs/theory.md §12.1).
pub const MAX_PACKING_PASSES: usize = 10_000;

/// Largest packing coefficient `A` (`particles.packing.coefficient`) [-]: repeated shifting with
/// a constant `A h²` grew instead of relaxing at `A` = 0.5 (docs/theory.md §12.1).
pub const MAX_PACKING_COEFFICIENT: Real = 0.2;

/// Checks every value of a parsed case against its allowed range and the geometry for
/// consistency. The first problem is returned, with the line of the offending field.
pub fn validate(loaded: &LoadedCase, text: &str) -> Result<(), CaseError> {
    let c = &loaded.case;
    let fail = |field: &str, message: String| CaseError::Invalid {
        file: loaded.file.clone(),
        line: field_line(text, field),
        field: field.to_string(),
        message,
    };
    let positive = |field: &str, v: Real| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(fail(
                field,
                format!("must be a positive finite number, got {}", num(v)),
            ))
        }
    };
    let in_range = |field: &str, v: Real, lo: Real, hi: Real| {
        if v.is_finite() && v >= lo && v <= hi {
            Ok(())
        } else {
            let lower = if lo == Real::MIN_POSITIVE {
                "(0".to_string()
            } else {
                format!("[{}", num(lo))
            };
            Err(fail(
                field,
                format!("must lie in {lower}, {}], got {}", num(hi), num(v)),
            ))
        }
    };
    if c.dimension != 2 {
        return Err(fail(
            "dimension",
            format!(
                "must be 2 (the 3D runner is not available yet), got {}",
                c.dimension
            ),
        ));
    }
    let d = c.dimension;
    let vector = |field: &str, v: &[Real]| {
        if v.len() != d {
            Err(fail(
                field,
                format!("must have {d} components (one per axis), got {}", v.len()),
            ))
        } else if v.iter().any(|x| !x.is_finite()) {
            Err(fail(field, "components must be finite numbers".into()))
        } else {
            Ok(())
        }
    };
    positive("end_time", c.end_time)?;
    if let Some(dt) = c.output_interval {
        in_range("output_interval", dt, Real::MIN_POSITIVE, c.end_time)?;
    }
    if let Some(t) = c.output.checkpoint_interval {
        positive("output.checkpoint_interval", t)?;
    }
    if let Some(t) = c.output.checkpoint_wall_interval {
        positive("output.checkpoint_wall_interval", t)?;
    }
    if c.output.checkpoints_kept == 0 {
        return Err(fail(
            "output.checkpoints_kept",
            "must be at least 1, got 0".into(),
        ));
    }
    in_range("fluid.density", c.fluid.density, 1.0, 1e5)?;
    in_range("fluid.viscosity", c.fluid.viscosity, 0.0, 1.0)?;
    vector("fluid.gravity", &c.fluid.gravity)?;
    let g = &c.fluid.gravity;
    let g_norm = g.iter().fold(0.0, |a: Real, x| a.hypot(*x));
    if !c.fluid.allow_unusual_gravity {
        if g[d - 1] >= 0.0 {
            return Err(fail(
                "fluid.gravity",
                format!(
                    "its vertical (last) component must be negative (gravity pointing down), got {}; set fluid.allow_unusual_gravity = true to run with it anyway",
                    num(g[d - 1])
                ),
            ));
        }
        if g_norm > crate::case::MAX_USUAL_GRAVITY {
            return Err(fail(
                "fluid.gravity",
                format!(
                    "|g| = {} m/s² is more than {} m/s² (10 g; check the units); set fluid.allow_unusual_gravity = true to run with it anyway",
                    num(g_norm),
                    crate::case::MAX_USUAL_GRAVITY
                ),
            ));
        }
    } else if g_norm >= 1e6 {
        return Err(fail(
            "fluid.gravity",
            format!("|g| must be below 10⁶ m/s², got {}", num(g_norm)),
        ));
    }
    let dx = c.particles.spacing;
    positive("particles.spacing", dx)?;
    in_range(
        "particles.smoothing_ratio",
        c.particles.smoothing_ratio,
        1.0,
        2.0,
    )?;
    if let Some(packing) = &c.particles.packing {
        in_range(
            "particles.packing.passes",
            packing.passes as Real,
            1.0,
            MAX_PACKING_PASSES as Real,
        )?;
        in_range(
            "particles.packing.coefficient",
            packing.coefficient,
            Real::MIN_POSITIVE,
            MAX_PACKING_COEFFICIENT,
        )?;
    }
    vector("tank.min", &c.tank.min)?;
    vector("tank.max", &c.tank.max)?;
    for k in 0..d {
        let extent = c.tank.max[k] - c.tank.min[k];
        if extent <= 0.0 {
            return Err(fail(
                "tank.max",
                format!(
                    "must be greater than tank.min on axis {k}, got max {} m against min {} m",
                    num(c.tank.max[k]),
                    num(c.tank.min[k])
                ),
            ));
        }
        if extent < MIN_PARTICLES_ACROSS * dx {
            return Err(fail(
                "particles.spacing",
                format!(
                    "Δx = {} m leaves fewer than {MIN_PARTICLES_ACROSS} particles across the tank's {} m on axis {k}: the spacing must be at most {} m",
                    num(dx),
                    num(extent),
                    num(extent / MIN_PARTICLES_ACROSS)
                ),
            ));
        }
        let cells = extent / dx;
        if (cells - cells.round()).abs() > 1e-6 * cells.max(1.0) {
            return Err(fail(
                "tank.max",
                format!(
                    "the tank extent on axis {k} ({} m) must be a whole number of particle spacings (Δx = {} m): {cells:.4} spacings",
                    num(extent),
                    num(dx)
                ),
            ));
        }
    }
    if c.fluid_region.is_empty() {
        return Err(fail(
            "fluid_region",
            "at least one [[fluid_region]] is required".into(),
        ));
    }
    let tol = 1e-9 * dx;
    for (r, region) in c.fluid_region.iter().enumerate() {
        let field = |name: &str| format!("fluid_region.{r}.{name}");
        vector(&field("min"), &region.min)?;
        vector(&field("max"), &region.max)?;
        if let Some(v) = &region.velocity {
            vector(&field("velocity"), v)?;
        }
        for k in 0..d {
            if region.min[k] < c.tank.min[k] - tol || region.max[k] > c.tank.max[k] + tol {
                return Err(fail(
                    &field(if region.min[k] < c.tank.min[k] - tol { "min" } else { "max" }),
                    format!(
                        "the fluid region must lie inside the tank: on axis {k} it spans [{}, {}] m, the tank [{}, {}] m",
                        num(region.min[k]),
                        num(region.max[k]),
                        num(c.tank.min[k]),
                        num(c.tank.max[k])
                    ),
                ));
            }
            if region.max[k] <= region.min[k] {
                return Err(fail(
                    &field("max"),
                    format!(
                        "must be greater than min on axis {k} (the region's upper corner), got max {} m against min {} m",
                        num(region.max[k]),
                        num(region.min[k])
                    ),
                ));
            }
            let across = (region.max[k] - region.min[k]) / dx;
            if across < MIN_PARTICLES_ACROSS {
                return Err(fail(
                    &field("max"),
                    format!(
                        "the fluid region is {across:.2} particle spacings across on axis {k}; at least {MIN_PARTICLES_ACROSS} are needed (reduce particles.spacing)"
                    ),
                ));
            }
        }
    }
    let t = &c.time;
    in_range("time.cfl", t.cfl, 1e-4, 0.5)?;
    in_range("time.viscous", t.viscous, 1e-4, 0.5)?;
    in_range("time.force", t.force, 1e-4, 1.0)?;
    in_range("time.dt_max", t.dt_max, 1e-9, 1.0)?;
    if let Some(u) = t.velocity_scale {
        positive("time.velocity_scale", u)?;
    }
    in_range("time.velocity_floor", t.velocity_floor, 0.0, 1.0)?;
    in_range("time.surface_mode", t.surface_mode, 1e-4, 1.0)?;
    let s = &c.solver;
    in_range("solver.rel_tol", s.rel_tol(), 1e-15, 0.1)?;
    in_range("solver.abs_tol", s.abs_tol, 0.0, 1e6)?;
    if s.max_iters == 0 {
        return Err(fail("solver.max_iters", "must be at least 1".into()));
    }
    if let isph::pressure::solve::Preconditioner::Amg {
        rebuild_interval, ..
    } = s.preconditioner
    {
        if !(1..=1000).contains(&rebuild_interval) {
            return Err(fail(
                "solver.preconditioner.amg.rebuild_interval",
                format!("must be in [1, 1000] solves, got {rebuild_interval}"),
            ));
        }
    }
    let m = &c.method;
    match m.source() {
        Source::Mixed { alpha } => in_range("method.source.mixed.alpha", alpha, 0.0, 1.0)?,
        Source::Relaxed { time } => in_range("method.source.relaxed.time", time, 0.01, 100.0)?,
        Source::GravityRelaxed { time } => {
            in_range("method.source.gravity_relaxed.time", time, 0.01, 100.0)?
        }
        Source::DivergenceFree | Source::DensityInvariant => {}
    }
    // Below 0.01 the particle-scale pressure mode is nearly free and the solve stalls (at 0 it
    // did not converge in 2000 iterations); above 0.5 the energy bound of eq. 6.8 is lost.
    if let Projection::Exact { laplacian_weight } = m.projection {
        in_range(
            "method.projection.exact.laplacian_weight",
            laplacian_weight,
            0.01,
            0.5,
        )?;
    }
    in_range("method.moment_guard", m.moment_guard, 1e-8, 0.999)?;
    if let WallApproach::Relaxed { time } = m.wall_approach {
        in_range("method.wall_approach.relaxed.time", time, 0.01, 100.0)?;
    }
    check_shifting(m.shifting(), &in_range, &fail)?;
    match m.free_surface {
        FreeSurface::Mixed {
            beta1,
            beta2,
            gamma_f,
            gamma_dense,
        } => {
            in_range("method.free_surface.mixed.beta1", beta1, 0.1, 1.0)?;
            in_range("method.free_surface.mixed.beta2", beta2, beta1, 1.2)?;
            in_range("method.free_surface.mixed.gamma_f", gamma_f, 1e-3, 1.0)?;
            if let Some(g) = gamma_dense {
                in_range("method.free_surface.mixed.gamma_dense", g, gamma_f, 1.0)?;
            }
        }
        FreeSurface::DensityOnly { threshold } => {
            in_range(
                "method.free_surface.density_only.threshold",
                threshold,
                0.1,
                1.2,
            )?;
        }
    }
    // The surface offset is a fraction of the cell a surface particle stands for. The exact
    // projection's rows (eq. 6.7) have no surface particles among their unknowns.
    if let SurfacePressure::AtSurface { offset, .. } = m.surface_pressure() {
        in_range(
            "method.surface_pressure.at_surface.offset",
            offset,
            0.0,
            1.0,
        )?;
        if matches!(m.projection, Projection::Exact { .. }) {
            return Err(fail(
                "method.surface_pressure",
                "`at_surface` needs the approximate projection: the exact projection (eq. 6.7) \
                 keeps P = 0 on its surface particles"
                    .into(),
            ));
        }
    }
    if let SurfaceSuction::Released { passes } = m.surface_suction() {
        if !(1..=10).contains(&passes) {
            return Err(fail(
                "method.surface_suction.released.passes",
                format!("{passes} is outside the allowed range 1 to 10"),
            ));
        }
        if matches!(m.projection, Projection::Exact { .. }) {
            return Err(fail(
                "method.surface_suction",
                "`released` needs the approximate projection: the exact projection (eq. 6.7) \
                 solves for the interior particles only"
                    .into(),
            ));
        }
    }
    // The structures first: a probe fixed to one reads its (checked) shape.
    crate::structures::validate(c, &fail, &positive)?;
    let inside =
        |p: &[Real]| (0..d).all(|k| p[k] >= c.tank.min[k] - tol && p[k] <= c.tank.max[k] + tol);
    let mut names: Vec<(&str, String)> = Vec::new();
    for (k, p) in c.probes.pressure.iter().enumerate() {
        let field = format!("probes.pressure.{k}");
        vector(&format!("{field}.position"), &p.position)?;
        if let Some(name) = &p.body {
            let Some(s) = c.probe_body(p) else {
                let known: Vec<&str> = c.structure.iter().map(|s| s.name.as_str()).collect();
                return Err(fail(
                    &format!("{field}.body"),
                    format!("names no structure: {name:?} (the structures are {known:?})"),
                ));
            };
            let rest =
                s.rest_reference() + isph::math::Vector::<2>::new(p.position[0], p.position[d - 1]);
            if !inside(&[rest[0], rest[1]]) {
                return Err(fail(
                    &format!("{field}.position"),
                    format!(
                        "is in body coordinates (about the reference point of {name:?} at {:?} m); the probe at rest, {:?} m, lies outside the tank",
                        s.rest_reference().as_slice(),
                        rest.as_slice()
                    ),
                ));
            }
        } else if !inside(&p.position) {
            return Err(fail(
                &format!("{field}.position"),
                format!(
                    "the probe at {:?} m lies outside the tank {:?} to {:?} m",
                    p.position, c.tank.min, c.tank.max
                ),
            ));
        }
        if let Some(a) = p.sensor_size {
            if !c.is_wall_sensor(p) {
                return Err(fail(
                    &format!("{field}.sensor_size"),
                    "is only allowed for a wall sensor, a probe whose position lies on a tank \
                     face or on the surface of a fixed structure (or of the structure it is \
                     fixed to, with `body`)"
                        .into(),
                ));
            }
            let extent = (0..d)
                .map(|k| c.tank.max[k] - c.tank.min[k])
                .fold(0.0, Real::max);
            in_range(&format!("{field}.sensor_size"), a, 0.0, extent)?;
        }
        names.push((&p.name, format!("{field}.name")));
    }
    for (k, p) in c.probes.elevation.iter().enumerate() {
        let field = format!("probes.elevation.{k}");
        if p.x.len() != d - 1 {
            return Err(fail(
                &format!("{field}.x"),
                format!("must have {} component(s), got {}", d - 1, p.x.len()),
            ));
        }
        if (0..d - 1).any(|a| !(p.x[a] >= c.tank.min[a] - tol && p.x[a] <= c.tank.max[a] + tol)) {
            return Err(fail(
                &format!("{field}.x"),
                format!("the station {:?} m lies outside the tank", p.x),
            ));
        }
        names.push((&p.name, format!("{field}.name")));
    }
    for (k, p) in c.probes.front.iter().enumerate() {
        let field = format!("probes.front.{k}");
        if let Some(hm) = p.max_height {
            in_range(
                &format!("{field}.max_height"),
                hm,
                c.tank.min[d - 1],
                c.tank.max[d - 1],
            )?;
        }
        if let Some(mm) = &p.martin_moyce {
            positive(
                &format!("{field}.martin_moyce.column_width"),
                mm.column_width,
            )?;
            in_range(
                &format!("{field}.martin_moyce.wall"),
                mm.wall,
                c.tank.min[0] - tol,
                c.tank.max[0],
            )?;
        }
        names.push((&p.name, format!("{field}.name")));
    }
    in_range("coupling.tolerance", c.coupling.tolerance, 1e-12, 0.1)?;
    if c.coupling.max_iterations > 200 {
        return Err(fail(
            "coupling.max_iterations",
            format!("must lie in [0, 200], got {}", c.coupling.max_iterations),
        ));
    }
    match crate::structures::resolve(c, &c.base_dir.join("case.toml")) {
        Err(e) => return Err(fail(&e.field, e.message)),
        Ok(flume) => crate::structures::check_prescribed_travel(c, &flume, &fail)?,
    }
    for (k, (name, field)) in names.iter().enumerate() {
        let ok = !name.is_empty()
            && *name != "time"
            && name
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-');
        if !ok {
            return Err(fail(field, format!("probe names must be non-empty, made of letters, digits, '_' or '-', and not `time`; got {name:?}")));
        }
        if names[..k].iter().any(|(other, _)| other == name) {
            return Err(fail(field, format!("probe name {name:?} is used twice")));
        }
    }
    Ok(())
}

/// Particle counts estimated from the geometry alone, without building anything.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Fluid particles: the fluid regions' areas over Δx² (overlaps and structures not taken
    /// off, so rather more than the case builds).
    pub fluid: Real,
    /// Wall and dummy particles: the tank's walls, the paddle and each structure's bounding
    /// box, one wall layer and the dummy layers deep.
    pub boundary: Real,
    /// Memory of a run [bytes] ([`estimated_bytes`] with the pairs a lattice has).
    pub bytes: Real,
}

/// The case's particle counts and memory from its geometry: within a second whatever the
/// resolution, so that a case too large for the machine is refused before it is built.
pub fn estimate(c: &crate::case::Case) -> Estimate {
    let dx = c.particles.spacing;
    let ratio = c.particles.smoothing_ratio;
    let layers = 1.0 + (2.0 * ratio).ceil();
    let fluid: Real = c
        .fluid_region
        .iter()
        .map(|r| {
            (0..2)
                .map(|k| ((r.max[k] - r.min[k]) / dx).max(0.0))
                .product::<Real>()
        })
        .sum();
    let (lx, lz) = (c.tank.max[0] - c.tank.min[0], c.tank.max[1] - c.tank.min[1]);
    let mut walls = (lx + 2.0 * lz) / dx + 4.0 * layers;
    if c.wavemaker.is_some() {
        walls += lz / dx;
    }
    for s in &c.structure {
        let (lo, hi) = crate::structures::shape_bounds(&s.shape());
        walls += 2.0 * ((hi - lo).x + (hi - lo).y) / dx;
    }
    let boundary = walls * layers;
    let n = fluid + boundary;
    let support = std::f64::consts::PI * (2.0 * ratio).powi(2);
    // A lattice has about π (2h + skin)² / Δx² pairs a particle, the skin 0.25 h at the
    // default C_CFL.
    let pairs = std::f64::consts::PI * (2.25 * ratio).powi(2);
    Estimate {
        fluid,
        boundary,
        bytes: estimated_bytes(n as usize, (n * pairs) as usize, support),
    }
}

/// Memory the machine has for a run [bytes]: `MemAvailable` of `/proc/meminfo` (None where it
/// cannot be read).
pub fn available_memory() -> Option<Real> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: Real = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// Refuses a case whose estimated memory ([`estimate`]) exceeds `limit` bytes (the machine's
/// available memory, or `--max-memory`), with the numbers.
pub fn refuse_if_too_large(loaded: &LoadedCase, limit: Option<(Real, &str)>) -> Result<(), String> {
    let Some((limit, what)) = limit else {
        return Ok(());
    };
    let e = estimate(&loaded.case);
    if e.bytes <= limit {
        return Ok(());
    }
    Err(format!(
        "{}: the case needs about {} ({:.3e} particles: {:.3e} fluid, {:.3e} wall and dummy, estimated from the geometry at Δx = {} m), more than the {} {what}; use a coarser particles.spacing (memory falls with Δx²) or a larger machine",
        loaded.file.display(),
        bytes_text(e.bytes),
        e.fluid + e.boundary,
        e.fluid,
        e.boundary,
        num(loaded.case.particles.spacing),
        bytes_text(limit)
    ))
}

const GIB: Real = 1024.0 * 1024.0 * 1024.0;

/// `b` bytes in GiB, or MiB below one GiB.
fn bytes_text(b: Real) -> String {
    if b >= GIB {
        format!("{:.2} GiB", b / GIB)
    } else {
        format!("{:.1} MiB", b / (1024.0 * 1024.0))
    }
}

/// What is legal in a case but suspicious: each a sentence naming the field.
pub fn warnings(loaded: &LoadedCase) -> Vec<String> {
    let c = &loaded.case;
    let mut out = Vec::new();
    let dx = c.particles.spacing;
    let g = crate::case::norm(&c.fluid.gravity);
    if let Some(w) = &c.wavemaker {
        let depth = w.depth.unwrap_or_else(|| c.depth_scale());
        if let (
            crate::structures::PaddleMotion::Regular {
                height,
                period,
                wavelength,
                ..
            },
            true,
        ) = (&w.motion, g > 0.0)
        {
            let (_, length) = crate::structures::regular_wave(*period, *wavelength, depth, g);
            let tank = c.tank.max[0] - c.tank.min[0];
            if length / dx < 40.0 {
                out.push(format!(
                    "wavemaker.motion.regular: {:.0} particle spacings per wavelength (L = {} m); below about 40 the wave height decays along the flume",
                    length / dx,
                    num(length)
                ));
            }
            if height / dx < 6.0 {
                out.push(format!(
                    "wavemaker.motion.regular.height: {:.1} particle spacings per wave height (H = {} m); below about 6 the crest is not resolved",
                    height / dx,
                    num(*height)
                ));
            }
            if tank < 2.0 * length {
                out.push(format!(
                    "tank.max: the tank ({} m) holds fewer than two wavelengths (L = {} m): no room for a measuring section and an absorber",
                    num(tank),
                    num(length)
                ));
            }
            if c.damping.is_empty() && c.structure.is_empty() {
                out.push(
                    "damping: regular waves without a [[damping]] zone or a beach reflect from the far wall and come back to the paddle".into(),
                );
            }
        }
    }
    if let Some(w) = relaxation_warning(c, g) {
        out.push(w);
    }
    out
}

/// Smallest relaxation time of the density term, in units of the gravity time `√(h/g)` of a
/// smoothing length, below which a case with a body or a wavemaker is warned: a heeled box in
/// still water gained 16 J/m in 3 s at 0.049 and 0.04 J/m at 0.11 (record 0041).
pub const MIN_RELAXATION_GRAVITY_TIMES: Real = 0.1;

/// The warning for a case with structures or a wavemaker whose relaxed source (eq. 6.1b) has
/// `τ = c_τ h/u_ref` under [`MIN_RELAXATION_GRAVITY_TIMES`] `√(h/g)`: usually the default
/// velocity scale `2√(gH)` of a dam break, too fast for waves and bodies.
fn relaxation_warning(c: &crate::case::Case, g: Real) -> Option<String> {
    let isph::pressure::source::Source::Relaxed { time } = c.method.source() else {
        return None;
    };
    if (c.wavemaker.is_none() && c.structure.is_empty()) || g <= 0.0 {
        return None;
    }
    let h = c.particles.smoothing_ratio * c.particles.spacing;
    let u_ref = c
        .time
        .velocity_scale
        .unwrap_or_else(|| c.default_velocity_scale());
    let tau = time * h / u_ref;
    let ratio = tau * (g / h).sqrt();
    if ratio >= MIN_RELAXATION_GRAVITY_TIMES {
        return None;
    }
    // The largest velocity scale that keeps τ at the bound.
    let u_max = time * h / (MIN_RELAXATION_GRAVITY_TIMES * (h / g).sqrt());
    Some(format!(
        "time.velocity_scale: u_ref = {:.2} m/s{} makes the density term's relaxation time τ = c_τ h/u_ref = {:.2} ms, {:.3} √(h/g); below {MIN_RELAXATION_GRAVITY_TIMES} bodies and walls in slow flows stir up the water (record 0041): give a velocity scale of at most {:.2} m/s if the flow stays well below it, or method.source = {{ gravity_relaxed = {{ time = 0.2 }} }}, whose relaxation time does not depend on it",
        u_ref,
        if c.time.velocity_scale.is_none() {
            " (the default 2√(gH), a dam break's front speed)"
        } else {
            ""
        },
        1e3 * tau,
        ratio,
        u_max
    ))
}

/// Particles above which `isph check` prints the geometric estimate instead of building the
/// particles for exact counts (building takes about 3 s a million particles).
pub const SUMMARY_BUILD_LIMIT: Real = 2e6;

/// What `isph check` prints: particle counts by kind, kernel support, initial Δt, memory.
pub fn summary(loaded: &LoadedCase) -> String {
    let c = &loaded.case;
    let e = estimate(c);
    if e.fluid + e.boundary > SUMMARY_BUILD_LIMIT {
        return format!(
            "case        {} ({})\nparticles   ≈ {:.3e} fluid, ≈ {:.3e} wall and dummy (estimated from the geometry; above {:.0e} particles they are not built for an exact count)\nmemory      ≈ {:.2} GiB (estimate)\n",
            loaded.name,
            loaded.file.display(),
            e.fluid,
            e.boundary,
            SUMMARY_BUILD_LIMIT,
            e.bytes / GIB
        );
    }
    let (sim, resolved) = match c.simulation() {
        Ok(built) => built,
        Err(e) => return format!("case {}: {e}\n", loaded.name),
    };
    let particles = &sim.particles;
    let p = &resolved.params;
    let h = p.smoothing_length;
    let support_particles = std::f64::consts::PI * (2.0 * h / p.spacing).powi(2);
    let dt0 = p
        .time_step
        .select(h, 0.0, p.viscosity, p.gravity.norm(), p.gravity.norm());
    let n = particles.len();
    let mut s = String::new();
    let _ = writeln!(s, "case        {} ({})", loaded.name, loaded.file.display());
    if !c.title.is_empty() {
        let _ = writeln!(s, "title       {}", c.title);
    }
    let _ = writeln!(s, "dimension   {}", c.dimension);
    let _ = writeln!(
        s,
        "particles   {} fluid, {} wall, {} dummy ({} in all)",
        particles.fluid().len(),
        particles.walls().len(),
        particles.dummies().len(),
        n
    );
    let _ = writeln!(
        s,
        "resolution  Δx = {} m, h = {:.4e} m (h/Δx = {}), kernel support ≈ {:.0} particles, {} dummy layers",
        p.spacing,
        h,
        c.particles.smoothing_ratio,
        support_particles,
        resolved.geometry.dummy_layers
    );
    let _ = writeln!(
        s,
        "time        end {} s, output every {} s, initial Δt ≈ {:.3e} s ({:?} limit, u_ref = {:.3} m/s, floor {} u_ref) → ≈ {:.0} steps",
        c.end_time,
        resolved.output_interval,
        dt0.dt,
        dt0.limit,
        p.time_step.velocity_scale,
        p.time_step.velocity_floor,
        c.end_time / dt0.dt
    );
    let _ = writeln!(
        s,
        "method      stabilization {:?}: source {:?}, projection {:?}, gradient {:?}, shifting {:?}, collision {:?}, wall {:?} (extrapolation {:?}, approach {:?}), free surface {:?}, surface pressure {:?}, surface suction {:?}",
        c.method.stabilization,
        c.method.source(),
        c.method.projection,
        c.method.gradient(),
        c.method.shifting(),
        c.method.collision(),
        c.method.wall_condition,
        c.method.wall_extrapolation,
        c.method.wall_approach,
        c.method.free_surface,
        c.method.surface_pressure(),
        c.method.surface_suction()
    );
    let _ = writeln!(
        s,
        "memory      ≈ {:.1} MiB (estimate)",
        estimated_bytes(n, sim.neighbors.n_pairs(), support_particles) / 1048576.0
    );
    let _ = writeln!(
        s,
        "probes      {}",
        resolved
            .scene
            .probes
            .iter()
            .map(|(n, _)| n.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    for (k, body) in sim.bodies.list.iter().enumerate() {
        let walls = particles
            .walls()
            .filter(|&w| usize::from(particles.body[w]) == k)
            .count();
        let what = match &body.motion {
            Motion::Fixed => "fixed".to_string(),
            Motion::Prescribed(pose) => {
                let (mut dx, mut da) = (0.0, 0.0);
                for k in 0..=1000 {
                    let q = pose(c.end_time * k as Real / 1000.0);
                    dx = Real::max(dx, q.offset.norm());
                    da = Real::max(da, q.angle.abs());
                }
                format!("prescribed, largest displacement {dx:.4} m, largest angle {da:.4} rad")
            }
            Motion::Floating(f) => {
                let release = body.hold.as_ref().map_or(String::new(), |h| {
                    let q = (h.pose)(h.until);
                    format!(
                        ", held until {} s at offset ({:.4}, {:.4}) m, angle {:.4} rad, then released",
                        h.until, q.offset[0], q.offset[1], q.angle
                    )
                });
                let spring = f.spring.map_or(String::new(), |sp| {
                    let inertia = [f.mass, f.mass, f.inertia];
                    let periods: Vec<String> = (0..3)
                        .map(|k| {
                            if sp.stiffness[k] > 0.0 {
                                format!(
                                    "{:.3} s",
                                    std::f64::consts::TAU * (inertia[k] / sp.stiffness[k]).sqrt()
                                )
                            } else {
                                "–".into()
                            }
                        })
                        .collect();
                    format!(
                        ", on a spring K = {:?}, C = {:?} (dry periods 2π√(m/K) {})",
                        sp.stiffness,
                        sp.damping,
                        periods.join(", ")
                    )
                });
                format!(
                    "floating, mass {:.3} kg/m, inertia {:.4} kg m about the centre of gravity ({:.4}, {:.4}) m, free [surge, heave, roll] = {:?}{release}{spring}",
                    f.mass, f.inertia, body.origin[0], body.origin[1], f.free
                )
            }
        };
        let _ = writeln!(
            s,
            "body        {}: {walls} wall particles, {what}",
            body.name
        );
    }
    s
}

/// Memory estimate [bytes] for `n` particles and `pairs` stored neighbour pairs, from the layout
/// measured on the 2D peer dam break (valgrind massif at 100 k particles, issue 5): 12 bytes a
/// stored pair (index and f32 kernel values), 12 bytes a PPE matrix entry (one per pair within
/// `2h`, `support_particles` a row, plus the diagonal), and about 550 bytes a particle for the
/// particle arrays, the step's scratch, the Krylov vectors and the AMG hierarchy. It came to
/// 1013 bytes a particle there, against 1014 measured (peak resident, `isph bench`).
fn estimated_bytes(n: usize, pairs: usize, support_particles: Real) -> Real {
    const PER_PARTICLE: Real = 550.0;
    const PER_PAIR: Real = 12.0;
    const PER_MATRIX_ENTRY: Real = 12.0;
    n as Real * (PER_PARTICLE + PER_MATRIX_ENTRY * (support_particles + 1.0))
        + pairs as Real * PER_PAIR
}

/// A range check `(field, value, lo, hi)` that names the field and its line on failure.
type RangeCheck<'a> = &'a dyn Fn(&str, Real, Real, Real) -> Result<(), CaseError>;

/// Ranges of the shifting coefficients (docs/theory.md §7.4).
fn check_shifting(
    shifting: Shifting,
    in_range: RangeCheck<'_>,
    fail: &dyn Fn(&str, String) -> CaseError,
) -> Result<(), CaseError> {
    let (name, diffusion, r, n, max_shift) = match shifting {
        Shifting::None => return Ok(()),
        Shifting::Lind2012 {
            diffusion,
            r,
            n,
            div_r_threshold,
            max_shift,
            ..
        } => {
            in_range(
                "method.shifting.lind2012.div_r_threshold",
                div_r_threshold,
                0.0,
                3.0,
            )?;
            ("lind2012", diffusion, r, n, max_shift)
        }
        Shifting::Khayyer2017Ops {
            diffusion,
            r,
            n,
            splash_lambda,
            max_shift,
            ..
        } => {
            in_range(
                "method.shifting.khayyer2017_ops.splash_lambda",
                splash_lambda,
                0.0,
                1.0,
            )?;
            ("khayyer2017_ops", diffusion, r, n, max_shift)
        }
    };
    let (kind, a, a_max) = match diffusion {
        Diffusion::Constant { a } => ("constant", a, 1.0),
        Diffusion::Velocity { a } => ("velocity", a, 10.0),
    };
    in_range(
        &format!("method.shifting.{name}.diffusion.{kind}.a"),
        a,
        0.0,
        a_max,
    )?;
    in_range(&format!("method.shifting.{name}.r"), r, 0.0, 1.0)?;
    if !(1..=8).contains(&n) {
        return Err(fail(
            &format!("method.shifting.{name}.n"),
            format!("must be in [1, 8], got {n}"),
        ));
    }
    in_range(
        &format!("method.shifting.{name}.max_shift"),
        max_shift,
        0.0,
        0.5,
    )
}

#[cfg(test)]
mod tests {
    use super::{num, warnings};

    fn warned(extra: &str) -> Vec<String> {
        let text = format!(
            "dimension = 2\nend_time = 1.0\n[particles]\nspacing = 0.02\n[tank]\nmin = [0.0, 0.0]\nmax = [3.0, 0.8]\n[[fluid_region]]\nmin = [0.0, 0.0]\nmax = [3.0, 0.5]\n[[structure]]\nname = \"box\"\nrectangle = {{ min = [1.4, 0.4], max = [1.7, 0.6] }}\n{extra}"
        );
        let loaded = crate::case::parse(&text, std::path::Path::new("w.toml"), "w")
            .unwrap_or_else(|e| panic!("{e}"));
        warnings(&loaded)
    }

    /// A body in a case left at the dam-break velocity scale (2√(gH) = 4.4 m/s at 0.5 m depth:
    /// τ = 0.049 √(h/g)) is warned, naming the setting, the largest velocity scale that keeps τ
    /// at 0.1 √(h/g) and the gravity-relaxed source; at 2 m/s it is not.
    #[test]
    fn a_body_at_the_dam_break_velocity_scale_is_warned() {
        let w = warned("");
        assert!(
            w.iter().any(|m| m.starts_with("time.velocity_scale")
                && m.contains("0.049 √(h/g)")
                && m.contains("at most 2.17 m/s")
                && m.contains("gravity_relaxed")),
            "{w:?}"
        );
        assert!(warned("[time]\nvelocity_scale = 2.0\n").is_empty());
    }

    #[test]
    fn numbers_in_messages_are_short() {
        assert_eq!(num(0.31200000000000006), "0.312");
        assert_eq!(num(f64::MIN_POSITIVE), "2.22507e-308");
        assert_eq!(num(1e308), "1e308");
        assert_eq!(num(0.0028575), "0.0028575");
        assert_eq!(num(-9.81), "-9.81");
        assert_eq!(num(1000.0), "1000");
        assert_eq!(num(123456.0), "123456");
        assert_eq!(num(0.0), "0");
    }
}

"""Named variants of the seed's density homogenisation.

A variant is a preset of backend options; any option given explicitly in a
case overrides the preset.  ``literal`` is the paper read word for word and
is kept for the record (it is unstable on a resting column: see the report);
``default`` is the best reading we can justify.  Each difference between them
is an option of its own, so its effect can be measured alone.
"""

VARIANTS = {
    "literal": {
        # seed section 2.3: iterate "until the density of every particle is within
        # +-1 % of the mean density": two-sided, and only when out of tolerance.
        "correction": "two-sided",
        "min_correction_iterations": 0,
        # seed section 2.4: surface particles get "the mean density of the interior"
        "surface_density": "interior-mean",
        "artificial_viscosity": 0.0,
        "deficit_compensation": False,
        "pressure_kernel_gradient": "m4",
        "pressure_output": "particle",
        "wall_pressure_gravity": False,
        "compression_rate_limit": False,
        "wall_clearance": 0.0,
        "wall_contact": 0.0,
        # seed section 2.5: real time advanced by the Jameson-Baker four-stage scheme
        "time_integrator": "jameson-rk4",
    },
    "default": {
        # compressive-only correction: a free-surface flow carries no tension, and a
        # negative EOS pressure next to the surface or in wall corners (where the
        # kernel is truncated) clumps particles (probe_findings.md)
        "correction": "one-sided",
        # one correction pass every step: the pressure then acts every step instead
        # of in bursts when the tolerance is broken, so the recovered pressure is a
        # smooth field (the tolerance still caps the density error)
        "min_correction_iterations": 1,
        # surface particles keep their own density; the truncated kernel is
        # compensated instead (density_correction.py)
        "surface_density": "summation",
        "deficit_compensation": True,
        # a little artificial viscosity damps the particle-scale velocity noise
        # (hydrostatic tank nz = 20: vrms 0.012 -> 0.0015 sqrt(gH)) without the
        # frozen-in lattice defects that 0.05 leaves
        "artificial_viscosity": 0.02,
        # the M4 gradient vanishes as q -> 0; at h = 2d the nearest neighbours
        # (q = 1/2) are where a compressive stress is unstable (Swegle 1995) and
        # rows of particles pair up under hydrostatic load: Thomas-Couchman cures it
        "pressure_kernel_gradient": "thomas-couchman",
        # the per-particle recovered pressure carries a particle-scale (odd-even)
        # noise that the kernel does not see; report its kernel average
        "pressure_output": "kernel-average",
        # walls continue the hydrostatic gradient (Adami 2012), instead of taking the
        # plain mean of the fluid next to them (which under-presses the bottom rows)
        "wall_pressure_gravity": True,
        # thin films and splashes (under-dense: truncated kernels) resist compression
        # step by step instead of only once they reach rho0; stops films sinking into walls
        "compression_rate_limit": True,
        # walls hold the fluid by their boundary condition: the wall-contact constraint
        # (common/wall_contact.py), solved inside the correction, keeps every fluid particle's
        # wall share of density at most what it is 0.4 d off the face.  Measured with the safety
        # net off (sphbench run ... --set backend.isph-numba.wall_clearance=0): without the
        # contact the kernel wall lets under-dense particles through (dam break a/dx = 20: 14
        # behind the floor, 40: 65, slope 19.5 degrees: 495, sessile drop: 2); with it at 0.4 d,
        # none, and the gated metrics within 1-2 % of the net's (dam break 20: front RMS 0.0814
        # both).  At 0.5 d (a lattice's first row) it also acts on a resting tank's bottom row,
        # whose particles sit down to 0.34 d under the kernel wall alone: the hydrostatic
        # pressure error at 20 went 0.446 -> 0.606 %; at 0.4 d, 0.449 %.
        "wall_contact": 0.4,
        # the old safety net (a particle closer than 0.25 d to a face put back there after the
        # correction, its impulse unrecorded) is off; it stays an option, counted in
        # wall_guard_moves when on
        "wall_clearance": 0.0,
        # the explicit terms by forward Euler (one neighbour pass) where dt is inside its
        # viscous limit and the case has no surface tension (the viscous number dt nu / h_k^2
        # of the cases is 0.002-0.04 against Euler's limit 0.125; hydrostatic at 40: pressure
        # L2 0.577 % against 0.574 % with four stages), by the last two of the seed's stages
        # (1/2, 1) with surface tension, and by all four where dt is beyond Euler's limit.
        # With surface tension one stage is not enough: the later stages let viscosity act
        # on the capillary impulse within the step (a term dt^2/2 A f_cap), and the drop at
        # rest at R0 = 10 d came out at -5.2 % of gamma/R with Euler, -0.1 % with two
        # stages, -1.0 % with four (background current Ca 0.0073, 0.0032, 0.0030)
        "time_integrator": "auto",
    },
}


def resolve_variant(options: dict) -> dict:
    """Options with the variant's preset filled in where not given explicitly.

    ``options`` holds only what the case gave, plus ``variant``.
    """
    name = options.get("variant", "default")
    if name not in VARIANTS:
        from ..interface import BackendOptionError
        raise BackendOptionError(f"backend option variant: unknown variant {name!r}; allowed: {', '.join(VARIANTS)}")
    out = dict(VARIANTS[name])
    out.update({k: v for k, v in options.items() if v is not None})
    out["variant"] = name
    return out

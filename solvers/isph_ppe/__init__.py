"""isph-ppe: projection incompressible SPH with a pressure Poisson equation (issue 17)."""

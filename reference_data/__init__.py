"""Reference solutions and experimental data for validating SPH solvers.

Modules (import them explicitly; nothing is loaded eagerly):

``martin_moyce``
    Martin & Moyce (1952) dam-break surge-front data (n^2 = 2), the conversion
    between dimensional and M&M dimensionless time, and the Ritter front.
``hydrostatic``
    Exact pressure and side-wall force of a fluid column at rest
    (hydrostatic-tank test of Adami, Hu & Adams 2012).
``huppert_slope``
    Huppert (1982) similarity solutions for a 2D viscous current of fixed area
    on a slope and on a horizontal plane, with validity numbers.
``laplace_drop``
    Young-Laplace pressure jump of a 2D drop, and the Rayleigh/Lamb capillary
    oscillation frequency of its mode n with its weak viscous damping.
``neumann_stefan``
    One- and two-phase Neumann solutions for freezing of a semi-infinite
    liquid, and the erfc conduction transient without phase change.

Data files and their provenance are listed in this package's README.md.
All quantities are SI.
"""

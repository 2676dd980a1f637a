/* The poppet valve's full nonlinear model, one design, in C: the same equations as the
   workbench's numpy definition (rom/physics/model.py, params.py, flows.py; docs/model.md).
   The FMU (fmu_me.c) calls poppet_params() whenever a parameter changes and poppet_rhs()
   for the derivatives. tests/test_fmu.py holds this file to the numpy definition on random
   designs and states. */
#include <math.h>
#include "poppet_model.h"

#define P_ATM 101325.0
#define GAMMA_AIR 1.4
#define V_COULOMB 1e-4
#define Z_SMALL 1e-8

static double fluid_nu(int fluid, double temp_c) {  /* kinematic viscosity [m^2/s], ASTM D341 */
    int n = FLUID_SEGMENTS[fluid];
    double a = FLUID_WALTHER[fluid][n - 1][1], b = FLUID_WALTHER[fluid][n - 1][2];
    for (int i = n - 2; i >= 0; i--) {
        if (temp_c <= FLUID_WALTHER[fluid][i][0]) {
            a = FLUID_WALTHER[fluid][i][1];
            b = FLUID_WALTHER[fluid][i][2];
        }
    }
    return (pow(10.0, pow(10.0, a - b * log10(temp_c + 273.15))) - 0.7) * 1e-6;
}

static double fluid_rho(int fluid, double temp_c) {
    return FLUID_RHO[fluid][0] * (1 - FLUID_RHO[fluid][2] * (temp_c - FLUID_RHO[fluid][1]));
}

void poppet_params(const double *d, int fluid, int paper_force, double *q) {
    /* d: the numeric design fields in DESIGN_FIELD order (public units) */
    double rho = fluid_rho(fluid, d[F_FLUID_TEMP_C]), nu = fluid_nu(fluid, d[F_FLUID_TEMP_C]);
    double mu = rho * nu, alpha = d[F_CONE_HALF_ANGLE_DEG] * M_PI / 180.0;
    double d1 = d[F_SEAT_DIAMETER_MM] * 1e-3, d3 = d[F_SPOOL_DIAMETER_MM] * 1e-3;
    double d_or = d[F_ORIFICE_DIAMETER_MM] * 1e-3, m = d[F_SPOOL_MASS_G] * 1e-3;
    double kc = d[F_CONTACT_STIFFNESS_N_PER_MM] * 1e3, d_ret = d[F_RETURN_LINE_DIAMETER_MM] * 1e-3;
    q[A1] = M_PI * d1 * d1 / 4;
    q[AS] = M_PI * d3 * d3 / 4;
    q[AOR] = d[F_ORIFICE_COUNT] * M_PI * d_or * d_or / 4;
    q[D1] = d1;
    q[D_OR] = d_or;
    q[SA] = sin(alpha);
    q[CA] = cos(alpha);
    q[M] = m;
    q[K] = d[F_SPRING_RATE_N_PER_MM] * 1e3;
    q[X0] = d[F_SPRING_PRELOAD_MM] * 1e-3;
    q[XMAX] = d[F_MAX_STROKE_MM] * 1e-3;
    q[CV] = mu * M_PI * d3 * d[F_GUIDE_LENGTH_MM] * 1e-3 / (d[F_RADIAL_CLEARANCE_UM] * 1e-6);
    q[L] = d[F_DAMPING_LENGTH_MM] * 1e-3;
    q[V1] = d[F_INLET_VOLUME_CM3] * 1e-6;
    q[V2] = d[F_SPOOL_TOP_VOLUME_CM3] * 1e-6;
    q[V3] = d[F_RETURN_VOLUME_CM3] * 1e-6;
    q[GRET] = M_PI * pow(d_ret, 4) / (128 * mu * d[F_RETURN_LINE_LENGTH_M]);
    q[Q0] = d[F_FLOW_LPM] / 60e3;
    q[PT] = d[F_TANK_PRESSURE_MPA] * 1e6;
    q[RHO] = rho;
    q[NU] = nu;
    q[E] = d[F_BULK_MODULUS_MPA] * 1e6;
    q[EPS] = d[F_RIPPLE_PCT] / 100;
    q[WR] = 2 * M_PI * d[F_RIPPLE_FREQ_HZ];
    q[CD_SEAT] = d[F_DISCHARGE_COEFF];
    q[CD_OR] = d[F_ORIFICE_COEFF];
    q[LAM_C] = d[F_CRITICAL_FLOW_NUMBER];
    q[KJ] = d[F_JET_FORCE_COEFF];
    q[KC] = kc;
    q[CC] = 2 * d[F_CONTACT_DAMPING_RATIO] * sqrt(kc * m);
    q[FC] = d[F_COULOMB_FRICTION_N];
    q[A0] = d[F_AIR_FRACTION_PCT] / 100;
    q[PAPER] = paper_force ? 1.0 : 0.0;
}

static double bulk(double pr, const double *q) {  /* E_e(p), constant E when a0 = 0 */
    if (q[A0] <= 0.0) return q[E];
    double pa = pr > 1e3 ? pr : 1e3;
    double a = q[A0] * pow(P_ATM / pa, 1 / GAMMA_AIR);
    return 1 / ((1 - a) / q[E] + a / (GAMMA_AIR * pa));
}

static double sgn(double v) { return v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0); }

void poppet_rhs(double t, const double *y, const double *q, double q_mean, double p_tank,
                double *dy, double *q_tank) {
    double x = y[0], v = y[1], p1 = y[2], p2 = y[3], p3 = y[4];
    double qin = q_mean * (1 + q[EPS] * sin(q[WR] * t));
    double aa = q[AS] - q[A1], rho = q[RHO];
    /* seat flow, Eq. (3)-(5), and its x-derivative for the transient flow force */
    double dp = p1 - p2, xs = x > 0 ? x : 0.0;
    double kappa = 4 * q[SA] / (q[NU] * q[LAM_C]);
    double area = M_PI * xs * q[SA] * (q[D1] - xs * q[SA] * q[CA]);
    double a_x = M_PI * q[SA] * (q[D1] - 2 * xs * q[SA] * q[CA]);
    double u = sqrt(2 * fabs(dp) / rho), z = kappa * xs * u, th = tanh(z), s = 1 - th * th;
    double qs = q[CD_SEAT] * sgn(dp) * u * area * th;
    double qs_x = q[CD_SEAT] * sgn(dp) * u * (a_x * th + area * s * kappa * u);
    /* return orifices, Eq. (8); return line, Eq. (10) */
    double dpo = p2 - p3, ko = 2 * q[D_OR] / (q[NU] * q[LAM_C]);
    double uo = sqrt(2 * fabs(dpo) / rho);
    double q23 = q[CD_OR] * q[AOR] * sgn(dpo) * uo * tanh(ko * uo);
    double qret = q[GRET] * (p3 - p_tank);
    /* steady flow force, Eq. (31) or the paper's Eq. (26) */
    double g = q[PAPER] > 0.5 ? q[KJ] * rho * (1 / q[A1] - q[SA] / q[AOR]) * qs * qs
                              : q[KJ] * q[CA] * rho * u * qs;
    /* penalty contacts at the seat and the stroke limit */
    double fs = 0.0;
    if (x < 0) fs = -q[KC] * x - q[CC] * v;
    else if (x > q[XMAX]) fs = -q[KC] * (x - q[XMAX]) - q[CC] * v;
    double thv = q[FC] != 0.0 ? tanh(v / V_COULOMB) : 0.0;
    double force = q[A1] * p1 + aa * p2 - q[AS] * p3 - q[K] * (q[X0] + x) - q[CV] * v
                   - q[FC] * thv - g - rho * q[L] * qs_x * v + fs;
    dy[0] = v;
    dy[1] = force / q[M];
    dy[2] = bulk(p1, q) / q[V1] * (qin - qs - q[A1] * v);
    dy[3] = bulk(p2, q) / (q[V2] + aa * x) * (qs - q23 - aa * v);
    dy[4] = bulk(p3, q) / (q[V3] - q[AS] * x) * (q23 + q[AS] * v - qret);
    if (q_tank) *q_tank = qret;
}

double poppet_intake(const double *y, const double *q, const double *dy) {
    /* the flow the valve draws at its inlet port [m^3/s], seat flow plus the spool's
       displacement (qs + A1 v), from poppet_rhs's dy run with no supply: Eq. (1) */
    return -dy[2] * q[V1] / bulk(y[2], q);
}

/* FMI 2.0 Model Exchange wrapper of the poppet model (poppet_model.c). The host integrates
   NX states (of y = x, v, p1, p2, p3, SI: STATE_MAP); inputs: the supply flow [L/min] and
   the tank pressure [MPa], or (INLET_PRESSURE) the inlet pressure [MPa] and the tank
   pressure, with p1 the input and the valve's intake flow an output; parameters: every
   design field (value references 100 + field index, in the design's units; fluid and
   flow_force are Integer parameters 200 and 201). The layout is poppet_model.h's. */
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include "fmi2Functions.h"
#include "poppet_model.h"

#define VR_PARAM 100
#define VR_FLUID 200
#define VR_FORCE 201

typedef struct {
    double d[N_FIELDS], q[NQ], y[5], time, inlet, tank_mpa;  /* inlet: L/min or MPa */
    int fluid, paper, dirty;
    fmi2CallbackFunctions cb;
    fmi2String name;
} Model;

static void refresh(Model *m) {
    if (m->dirty) {
        poppet_params(m->d, m->fluid, m->paper, m->q);
        m->dirty = 0;
    }
}

static void derivatives(Model *m, double *dy, double *q_tank, double *q_in) {
    /* dy: all five; q_in: the intake flow [m^3/s] (INLET_PRESSURE) */
    refresh(m);
#if INLET_PRESSURE
    m->y[2] = m->inlet * 1e6;
    poppet_rhs(m->time, m->y, m->q, 0.0, m->tank_mpa * 1e6, dy, q_tank);
    if (q_in) *q_in = poppet_intake(m->y, m->q, dy);
#else
    poppet_rhs(m->time, m->y, m->q, m->inlet / 60e3, m->tank_mpa * 1e6, dy, q_tank);
    if (q_in) *q_in = m->inlet / 60e3;
#endif
}

static void start(Model *m, fmi2CallbackFunctions cb, fmi2String name) {
    /* the design's start values, at rest (fmi2Instantiate, fmi2Reset) */
    memset(m, 0, sizeof(Model));
    memcpy(m->d, DESIGN_START, sizeof(m->d));
    m->fluid = FLUID_START;
    m->paper = FORCE_START;
    m->inlet = IN_START;
    m->tank_mpa = DESIGN_START[F_TANK_PRESSURE_MPA];
    for (int i = 0; i < 5; i++) m->y[i] = STATE_START[i];
#if INLET_PRESSURE
    m->y[2] = IN_START * 1e6;
#endif
    m->dirty = 1;
    m->cb = cb;
    m->name = name;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String location, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    (void)location; (void)visible; (void)logging;
    if (type != fmi2ModelExchange || strcmp(guid, MODEL_GUID) != 0) return NULL;
    Model *m = (Model *)calloc(1, sizeof(Model));
    if (!m) return NULL;
    start(m, cb ? *cb : m->cb, name);
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    ((Model *)c)->time = start;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { refresh((Model *)c); return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) {
    Model *m = (Model *)c;
    start(m, m->cb, m->name);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Model *m = (Model *)c;
    double dy[5], q_tank = 0.0, q_in = 0.0;
    derivatives(m, dy, &q_tank, &q_in);
    for (size_t i = 0; i < n; i++) {
        fmi2ValueReference r = vr[i];
        if (r < VR_DER) v[i] = m->y[STATE_MAP[r]];
        else if (r < VR_IN) v[i] = dy[STATE_MAP[r - VR_DER]];
        else if (r == VR_IN) v[i] = m->inlet;
        else if (r == VR_TANK) v[i] = m->tank_mpa;
        else if (r < VR_OUT + N_OUT) {
            switch (r - VR_OUT) {
                /* p_in_mpa, or q_in_lpm (INLET_PRESSURE) */
                case 0: v[i] = INLET_PRESSURE ? q_in * 60e3 : m->y[2] / 1e6; break;
                case 1: v[i] = m->y[0] * 1e3; break;  /* x_mm */
                case 2: v[i] = m->y[1] * 1e3; break;  /* v_mm_per_s */
                case 3: v[i] = m->y[3] / 1e6; break;  /* p2_mpa */
                case 4: v[i] = m->y[4] / 1e6; break;  /* p3_mpa */
                default: v[i] = q_tank * 60e3;        /* q_tank_lpm */
            }
        } else if (r >= VR_PARAM && r < VR_PARAM + N_FIELDS) v[i] = m->d[r - VR_PARAM];
        else return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Model *m = (Model *)c;
    for (size_t i = 0; i < n; i++) {
        fmi2ValueReference r = vr[i];
        if (r < VR_DER) m->y[STATE_MAP[r]] = v[i];
        else if (r == VR_IN) m->inlet = v[i];
        else if (r == VR_TANK) m->tank_mpa = v[i];
        else if (r >= VR_PARAM && r < VR_PARAM + N_FIELDS) { m->d[r - VR_PARAM] = v[i]; m->dirty = 1; }
        else return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) {
    Model *m = (Model *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_FLUID) v[i] = m->fluid;
        else if (vr[i] == VR_FORCE) v[i] = m->paper;
        else return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    Model *m = (Model *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_FLUID && v[i] >= 0 && v[i] < N_FLUIDS) m->fluid = v[i];
        else if (vr[i] == VR_FORCE && (v[i] == 0 || v[i] == 1)) m->paper = v[i];
        else return fmi2Error;
        m->dirty = 1;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    Model *copy = (Model *)malloc(sizeof(Model));
    if (!copy) return fmi2Error;
    memcpy(copy, c, sizeof(Model));
    *s = copy;
    return fmi2OK;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    memcpy(c, s, sizeof(Model)); return fmi2OK;
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c; free(*s); *s = NULL; return fmi2OK;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)c; (void)s; *size = sizeof(Model); return fmi2OK;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size) {
    (void)c; if (size < sizeof(Model)) return fmi2Error; memcpy(b, s, sizeof(Model)); return fmi2OK;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s) {
    (void)c; if (size < sizeof(Model)) return fmi2Error;
    Model *copy = (Model *)malloc(sizeof(Model));
    if (!copy) return fmi2Error;
    memcpy(copy, b, sizeof(Model)); *s = copy; return fmi2OK;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error;
}

/* Model Exchange */
fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e) {
    (void)c;
    e->newDiscreteStatesNeeded = fmi2False;
    e->terminateSimulation = fmi2False;
    e->nominalsOfContinuousStatesChanged = fmi2False;
    e->valuesOfContinuousStatesChanged = fmi2False;
    e->nextEventTimeDefined = fmi2False;
    e->nextEventTime = 0.0;
    return fmi2OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSet,
                                       fmi2Boolean *enterEvent, fmi2Boolean *terminate) {
    (void)c; (void)noSet; *enterEvent = fmi2False; *terminate = fmi2False; return fmi2OK;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { ((Model *)c)->time = t; return fmi2OK; }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    if (nx != NX) return fmi2Error;
    for (size_t i = 0; i < NX; i++) ((Model *)c)->y[STATE_MAP[i]] = x[i];
    return fmi2OK;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    if (nx != NX) return fmi2Error;
    double dy[5];
    derivatives((Model *)c, dy, NULL, NULL);
    for (int i = 0; i < NX; i++) {
        dx[i] = dy[STATE_MAP[i]];
        if (!isfinite(dx[i])) return fmi2Error;
    }
    return fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    (void)c; (void)z; return nz ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    if (nx != NX) return fmi2Error;
    for (size_t i = 0; i < NX; i++) x[i] = ((Model *)c)->y[STATE_MAP[i]];
    return fmi2OK;
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)c;
    if (nx != NX) return fmi2Error;
    for (int i = 0; i < NX; i++) x[i] = STATE_NOMINAL[STATE_MAP[i]];
    return fmi2OK;
}

/* Co-Simulation is not offered (modelDescription.xml lists Model Exchange only) */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noPrior) {
    (void)c; (void)t; (void)h; (void)noPrior; return fmi2Error;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)c; (void)k; (void)v; return fmi2Error;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    (void)c; (void)k; (void)v; return fmi2Error;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)c; (void)k; (void)v; return fmi2Error;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)c; (void)k; (void)v; return fmi2Error;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)c; (void)k; (void)v; return fmi2Error;
}

"""Controllers as FMUs: export a controller as a source-code FMU, and run an FMU as a controller.

Export (`export_fmu`, `designer export-fmu`): a static K(alpha) (designer.gains) or an `lti`
controller (designer.controllers) becomes an FMI 2.0 (or 3.0) co-simulation FMU:
modelDescription.xml and one C source file in the .fmu zip, optionally with a binary compiled
for this platform by gcc. The FMU is the suite's control law in discrete time, one call per control period:
  inputs y1..yp (the measurement y = C_y x), output u [N] (the actuator force),
  u_k = C x_c,k + D y_k,  x_c,k+1 = A x_c,k + B y_k  (doStep advances x_c over one period),
  a static K(alpha) is D = K(alpha) with no state; a parameter sprung_mass_kg schedules it
  (alpha of eq. (42), affine in 1/m_s) before initialisation, as designer.gains.Gains does.
A continuous lti controller is discretised exactly (zero-order hold) at its control period
before export; its FMU refuses a doStep of any other size. The C arithmetic is the suite's
(designer.model.vertex_weights, the interpolation of K, and a 4-term dot product in the order
numpy's einsum sums it on x86-64: (p0 + p2) + (p1 + p3)), compiled without contraction
(-ffp-contract=off), so an exported state-feedback K(alpha) applies the very forces of the
static path (tests/test_fmu.py compares the force series exactly).

Running (`FmuProgram`, `FmuInstance`): fmpy 0.3.32 (the optional extra `fmu`) loads an FMI 2.0
or 3.0 co-simulation FMU; once per control period the suite sets the inputs to y_k, reads the
output as u_k and calls doStep(t_k, period). An FMU holds a binary: it runs only where the user
named it (designer.controllers.fmu_controller; `--fmu-controller PATH.fmu` on the command line),
never because a data file says so. A non-OK status, a variable name the FMU does not have, a
missing binary for this platform are one-line errors naming the FMU (designer.controllers maps
them to the suite's exit codes).
"""

from __future__ import annotations

import atexit
import ctypes
import hashlib
import io
import math
import os
import re
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np

from suite import files
from suite.errors import ControllerError, InputError

_GENERATION_TOOL = "suspension-validation designer export-fmu"
# The FMU's variables: inputs y1..yp take value references 1..p; these are the others.
_OUTPUT_VR = 0
_MASS_VR = 1000
_TIME_VR = 1001  # FMI 3.0's independent variable
_OUTPUT_NAME = "u"
_MASS_PARAMETER = "sprung_mass_kg"
# An FMU is a zip of a few files; an exported one is a few kB (with its binary ~20 kB).
_MAX_FMU_BYTES = 64 << 20
# Unpacked, an FMU's modelDescription.xml and all its members together may hold at most this
# [bytes]: a zip bomb (a few hundred kB that inflate to GB) is refused from its directory
# before anything is inflated. zipfile stops reading a member at its declared size.
_MAX_MODEL_DESCRIPTION_BYTES = 16 << 20
_MAX_FMU_UNPACKED_BYTES = 512 << 20


# -- export ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DiscreteLaw:
    """What an exported FMU computes: discrete matrices per vertex (one vertex: unscheduled),
    A (n, n), B (n, p), C (1, n), D (1, p), and the period they hold for (None: any period,
    a static gain)."""

    A: tuple[np.ndarray, ...]
    B: tuple[np.ndarray, ...]
    C: tuple[np.ndarray, ...]
    D: tuple[np.ndarray, ...]
    vertex_sprung_mass_kg: tuple[float, float] | None
    period_s: float | None
    C_y: np.ndarray
    name: str
    default_mass_kg: float

    @property
    def order(self) -> int:
        return self.A[0].shape[0]

    @property
    def inputs(self) -> int:
        return self.D[0].shape[1]


def _zoh(A: np.ndarray, B: np.ndarray, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    from scipy.linalg import expm

    n, p = B.shape
    M = np.zeros((n + p, n + p))
    M[:n, :n], M[:n, n:] = A, B
    E = expm(M * period_s)
    return E[:n, :n], E[:n, n:]


def discrete_law(spec: Any, *, control_period_s: float | None = None,
                 mass_kg: float | None = None) -> DiscreteLaw:
    """The law an FMU of `spec` (static Gains or LTIController) computes. A continuous lti
    controller needs a control period (`control_period_s`, else its own) and, if scheduled,
    one mass (`mass_kg`: its zero-order hold depends on the mass, and the FMU does not
    re-discretise); InputError otherwise."""
    from designer.gains import Gains

    if isinstance(spec, Gains):
        if control_period_s is not None:
            raise InputError("a static gain acts at every call: it takes no control period")
        if mass_kg is not None:
            raise InputError("static gains are scheduled inside the FMU (its parameter "
                             f"{_MASS_PARAMETER}): give no mass")
        masses = tuple(float(m) for m in spec.vertex_sprung_mass_kg)
        empty = np.zeros((0, 0))
        return DiscreteLaw(
            (empty, empty), (np.zeros((0, spec.C.shape[0])),) * 2, (np.zeros((1, 0)),) * 2,
            tuple(spec.K[i].reshape(1, -1) for i in range(2)), masses, None, spec.C, spec.name,
            0.5 * (masses[0] + masses[1]))
    if getattr(spec, "kind", None) != "lti":  # designer.controllers.LTIController
        raise InputError(f"an FMU is exported from static gains or an lti controller, not "
                         f"{type(spec).__name__}")
    vertices = spec.vertex_sprung_mass_kg
    if spec.is_discrete:
        if control_period_s is not None and not math.isclose(control_period_s, spec.dt_s,
                                                             rel_tol=1e-9):
            raise InputError(f"a discrete controller runs at its dt_s {spec.dt_s!r} s, not at "
                             f"{control_period_s!r} s")
        if mass_kg is not None:
            raise InputError("a discrete controller is scheduled inside the FMU: give no mass")
        systems = spec.systems
        period = spec.dt_s
    else:
        period = control_period_s or spec.control_period_s
        if period is None and spec.order == 0:
            pass  # a stateless map u = D y holds at any period, as a static gain does
        elif period is None:
            raise InputError(f"controller {spec.name!r} is continuous: give the control period "
                             f"it is discretised at (--control-period-s)")
        elif not (math.isfinite(period) and period > 0):
            raise InputError(f"control period must be finite and > 0, got {period!r}")
        if vertices is not None:
            if mass_kg is None:
                raise InputError(f"controller {spec.name!r} is continuous and scheduled: its "
                                 f"discretisation depends on the mass, so export it at one "
                                 f"(--mass-kg)")
            systems, vertices = (spec.at_mass(mass_kg),), None
        elif mass_kg is not None:
            raise InputError(f"controller {spec.name!r} is not scheduled: give no mass")
        else:
            systems = spec.systems
        discrete = []
        for s in systems:
            Ad, Bd = _zoh(s.A, s.B, period) if s.order else (s.A, s.B)
            discrete.append(type(s)(Ad, Bd, s.C, s.D))
        systems = tuple(discrete)
    if vertices is None:
        systems = (systems[0], systems[0])
        default = float(mass_kg) if mass_kg is not None else 1.0
    else:
        default = 0.5 * (vertices[0] + vertices[1])
    return DiscreteLaw(tuple(s.A for s in systems), tuple(s.B for s in systems),
                       tuple(s.C for s in systems), tuple(s.D for s in systems),
                       None if vertices is None else tuple(float(m) for m in vertices),
                       period, spec.C_y, spec.name, default)


def _model_identifier(name: str) -> str:
    """A C identifier from a controller name (the FMU's modelIdentifier and file names)."""
    ident = re.sub(r"[^A-Za-z0-9_]+", "_", name).strip("_")[:48] or "controller"
    return ident if ident[0].isalpha() else "c_" + ident


def _c_array(name: str, M: np.ndarray) -> str:
    values = ", ".join(repr(float(x)) for x in np.asarray(M, dtype=float).ravel()) or "0.0"
    return f"static const double {name}[] = {{{values}}};"


# The C source of every exported FMU: the controller (_C_CORE) and one FMI API (_C_FMI2 or
# _C_FMI3); @...@ are filled in by `c_source`. No allocation but the instance. Build without
# contraction (-ffp-contract=off): an FMA would round differently from the suite's arithmetic.
_C_CORE = r"""/* @NAME@: a suspension controller exported by @TOOL@.
 * u_k = C x_k + D y_k, x_k+1 = A x_k + B y_k (one doStep = one control period of
 * @PERIOD_TEXT@), scheduled on sprung_mass_kg between the vertices (alpha of eq. (42),
 * affine in 1/m_s). Build with -ffp-contract=off (no fused multiply-add).
 * FMI @FMI_VERSION@ co-simulation; headers fmi@V@Functions.h (Modelica Association, BSD-2). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi@V@Functions.h"

#define N_STATES @N@
#define N_INPUTS @P@
#define SCHEDULED @SCHEDULED@
#define PERIOD_S @PERIOD@   /* 0: any communication step (a static gain) */
#define GUID "@GUID@"

@ARRAYS@
static const double vertex_mass_kg[2] = {@M0@, @M1@};

typedef struct {
@API_FIELDS@
    double y[N_INPUTS + 1];
    double x[N_STATES + 1];
    double A[N_STATES * N_STATES + 1], B[N_STATES * N_INPUTS + 1], C[N_STATES + 1],
           D[N_INPUTS];
    double mass_kg, time;
    int initialised;
} Instance;

static void log_error(Instance *s, const char *message) {
@LOG_ERROR@
}

/* The matrices at the scheduling mass: alpha_1 = (1/m - 1/m_2) / (1/m_1 - 1/m_2), each
 * matrix alpha_1 M_1 + (1 - alpha_1) M_2, as designer.model.vertex_weights and
 * designer.gains.Gains.gain_at compute them. */
static int schedule(Instance *s) {
    int i;
    double a1 = 1.0, a2 = 0.0;
    if (SCHEDULED) {
        double inv1 = 1.0 / vertex_mass_kg[0], inv2 = 1.0 / vertex_mass_kg[1];
        if (!(s->mass_kg > 0.0) || !isfinite(s->mass_kg)) {
            log_error(s, "sprung_mass_kg must be finite and > 0");
            return 0;
        }
        a1 = (1.0 / s->mass_kg - inv2) / (inv1 - inv2);
        a2 = 1.0 - a1;
    }
    for (i = 0; i < N_STATES * N_STATES; i++) s->A[i] = a1 * A1[i] + a2 * A2[i];
    for (i = 0; i < N_STATES * N_INPUTS; i++) s->B[i] = a1 * B1[i] + a2 * B2[i];
    for (i = 0; i < N_STATES; i++) s->C[i] = a1 * C1[i] + a2 * C2[i];
    for (i = 0; i < N_INPUTS; i++) s->D[i] = a1 * D1[i] + a2 * D2[i];
    return 1;
}

/* sum_i a_i b_i with two accumulators (even and odd terms) added at the end: for four terms
 * (p0 + p2) + (p1 + p3), the order numpy's einsum sums u = F x in on x86-64. */
static double dot(const double *a, const double *b, int n) {
    double even = 0.0, odd = 0.0;
    int i;
    if (n == 0) return 0.0;
    if (n == 1) return a[0] * b[0];
    even = a[0] * b[0];
    odd = a[1] * b[1];
    for (i = 2; i + 1 < n; i += 2) {
        even += a[i] * b[i];
        odd += a[i + 1] * b[i + 1];
    }
    if (i < n) even += a[i] * b[i];
    return even + odd;
}

static double output(const Instance *s) {
    return N_STATES ? dot(s->C, s->x, N_STATES) + dot(s->D, s->y, N_INPUTS)
                    : dot(s->D, s->y, N_INPUTS);
}

/* One control period: x <- A x + B y; 0 (logged) for a step of another length than the
 * period the controller was discretised at. */
static int advance(Instance *s, double t, double h) {
    double next[N_STATES + 1];
    int i, j;
    if (PERIOD_S > 0.0 && fabs(h - PERIOD_S) > 1e-9 * PERIOD_S) {
        char message[160];
        snprintf(message, sizeof message, "communication step %.17g s is not the control "
                 "period %.17g s this controller was discretised at", h, (double)PERIOD_S);
        log_error(s, message);
        return 0;
    }
    for (i = 0; i < N_STATES; i++) {
        next[i] = dot(&s->A[i * N_STATES], s->x, N_STATES);
        for (j = 0; j < N_INPUTS; j++) next[i] += s->B[i * N_INPUTS + j] * s->y[j];
    }
    for (i = 0; i < N_STATES; i++) s->x[i] = next[i];
    s->time = t + h;
    return 1;
}

static int get_values(Instance *s, const fmi@V@ValueReference vr[], size_t n, double value[]) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] == @OUTPUT_VR@) value[i] = output(s);
        else if (vr[i] == @MASS_VR@) value[i] = s->mass_kg;
        else if (vr[i] == @TIME_VR@) value[i] = s->time;
        else if (vr[i] >= 1 && vr[i] <= N_INPUTS) value[i] = s->y[vr[i] - 1];
        else { log_error(s, "unknown value reference"); return 0; }
    }
    return 1;
}

static int set_values(Instance *s, const fmi@V@ValueReference vr[], size_t n,
                      const double value[]) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= 1 && vr[i] <= N_INPUTS) s->y[vr[i] - 1] = value[i];
        else if (vr[i] == @MASS_VR@ && !s->initialised) s->mass_kg = value[i];
        else { log_error(s, "value reference not settable now"); return 0; }
    }
    return 1;
}

/* An instance as instantiated and after a reset: no input, no state, the default mass. */
static void reset(Instance *s) {
    memset(s->y, 0, sizeof(s->y));
    memset(s->x, 0, sizeof(s->x));
    s->mass_kg = @DEFAULT_MASS@;
    s->time = 0.0;
    s->initialised = 0;
}

/* Leaving initialisation: the matrices at the mass set, the controller state at rest. */
static int initialise(Instance *s) {
    memset(s->x, 0, sizeof(s->x));
    if (!schedule(s)) return 0;
    s->initialised = 1;
    return 1;
}

"""

_C_FMI2 = r"""const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    Instance *s;
    (void)resources; (void)visible; (void)logging;
    if (!cb || !cb->allocateMemory || !cb->freeMemory) return NULL;
    if (type != fmi2CoSimulation || !guid || strcmp(guid, GUID) != 0) {
        if (cb->logger) cb->logger(cb->componentEnvironment, name, fmi2Error, "error",
                                   "wrong FMU type or GUID");
        return NULL;
    }
    s = (Instance *)cb->allocateMemory(1, sizeof(Instance));
    if (!s) return NULL;
    s->cb = *cb;
    s->name = name;
    reset(s);
    return s;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *s = (Instance *)c;
    if (s) s->cb.freeMemory(s);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDef, fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    ((Instance *)c)->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return initialise((Instance *)c) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c) { reset((Instance *)c); return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    return get_values((Instance *)c, vr, nvr, value) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    return set_values((Instance *)c, vr, nvr, value) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    (void)noSetPrior;
    return advance((Instance *)c, t, h) ? fmi2OK : fmi2Error;
}

/* What this FMU does not do: integers, booleans and strings (it has none), saved states,
 * derivatives, asynchronous steps. */
#define NONE_OR_ERROR return n ? fmi2Error : fmi2OK
typedef const fmi2ValueReference VRS[];
fmi2Status fmi2GetInteger(fmi2Component c, VRS vr, size_t n, fmi2Integer v[])
{ (void)c; (void)vr; (void)v; NONE_OR_ERROR; }
fmi2Status fmi2GetBoolean(fmi2Component c, VRS vr, size_t n, fmi2Boolean v[])
{ (void)c; (void)vr; (void)v; NONE_OR_ERROR; }
fmi2Status fmi2GetString(fmi2Component c, VRS vr, size_t n, fmi2String v[])
{ (void)c; (void)vr; (void)v; NONE_OR_ERROR; }
fmi2Status fmi2SetInteger(fmi2Component c, VRS vr, size_t n, const fmi2Integer v[])
{ (void)c; (void)vr; (void)v; NONE_OR_ERROR; }
fmi2Status fmi2SetBoolean(fmi2Component c, VRS vr, size_t n, const fmi2Boolean v[])
{ (void)c; (void)vr; (void)v; NONE_OR_ERROR; }
fmi2Status fmi2SetString(fmi2Component c, VRS vr, size_t n, const fmi2String v[])
{ (void)c; (void)vr; (void)v; NONE_OR_ERROR; }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *st)
{ (void)c; (void)st; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate st)
{ (void)c; (void)st; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *st)
{ (void)c; (void)st; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate st, size_t *n)
{ (void)c; (void)st; (void)n; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate st, fmi2Byte b[], size_t n)
{ (void)c; (void)st; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *st)
{ (void)c; (void)b; (void)n; (void)st; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, VRS u, size_t nu, VRS z, size_t nz,
                                        const fmi2Real dv[], fmi2Real df[])
{ (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)df; return fmi2Error; }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, VRS vr, size_t n,
                                       const fmi2Integer o[], const fmi2Real v[])
{ (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, VRS vr, size_t n,
                                        const fmi2Integer o[], fmi2Real v[])
{ (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v)
{ (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v)
{ (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v)
{ (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v)
{ (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v)
{ (void)c; (void)k; (void)v; return fmi2Discard; }
"""



_C_FMI3 = r"""const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn,
                               size_t nCategories, const fmi3String categories[]) {
    (void)instance; (void)loggingOn; (void)nCategories; (void)categories;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    Instance *s;
    (void)instanceName; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)eventModeUsed; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    if (!instantiationToken || strcmp(instantiationToken, GUID) != 0) {
        if (logMessage) logMessage(instanceEnvironment, fmi3Error, "error",
                                   "wrong instantiation token");
        return NULL;
    }
    s = (Instance *)calloc(1, sizeof(Instance));
    if (!s) return NULL;
    s->env = instanceEnvironment;
    s->log = logMessage;
    reset(s);
    return s;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    ((Instance *)instance)->time = startTime;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    return initialise((Instance *)instance) ? fmi3OK : fmi3Error;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) { (void)instance; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance instance) { (void)instance; return fmi3OK; }

fmi3Status fmi3Reset(fmi3Instance instance) { reset((Instance *)instance); return fmi3OK; }

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    if (nValues != nvr) return fmi3Error;
    return get_values((Instance *)instance, vr, nvr, values) ? fmi3OK : fmi3Error;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    if (nValues != nvr) return fmi3Error;
    return set_values((Instance *)instance, vr, nvr, values) ? fmi3OK : fmi3Error;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Instance *s = (Instance *)instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    if (!advance(s, t, h)) return fmi3Error;
    *lastSuccessfulTime = s->time;
    return fmi3OK;
}

/* The rest of the FMI 3.0 API, which this controller does not use: an error if called. */
@FMI3_STUBS@
"""

_FMI3_IMPLEMENTED = ("fmi3GetVersion", "fmi3SetDebugLogging", "fmi3InstantiateCoSimulation",
                     "fmi3FreeInstance", "fmi3EnterInitializationMode",
                     "fmi3ExitInitializationMode", "fmi3EnterStepMode", "fmi3Terminate",
                     "fmi3Reset", "fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep")


def _fmi3_stubs() -> str:
    """A definition returning an error (NULL for an instantiation) for every FMI 3.0 function
    of the standard's header that the controller does not implement: an importer may look
    every one up."""
    text = (_fmi_headers_dir() / "fmi3FunctionTypes.h").read_text()
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    stubs = []
    for ret, name, params in re.findall(r"typedef\s+(fmi3Status|fmi3Instance)\s+(fmi3\w+)TYPE"
                                        r"\s*\(([^;]*?)\)\s*;", text, flags=re.S):
        if name in _FMI3_IMPLEMENTED:
            continue
        params = " ".join(params.split())
        body = "return fmi3Error;" if ret == "fmi3Status" else "return NULL;"
        stubs.append(f"{ret} {name}({params}) {{ {body} }}")
    return "\n".join(stubs) + "\n"


def _guid(law: DiscreteLaw, ident: str) -> str:
    """A GUID fixed by what the FMU computes (the same controller exports the same FMU)."""
    digest = hashlib.sha256(repr((ident, [M.tolist() for M in law.A + law.B + law.C + law.D],
                                  law.vertex_sprung_mass_kg, law.period_s)).encode()).digest()
    return "{" + str(uuid.UUID(bytes=digest[:16])) + "}"


_API = {
    2: {"API_FIELDS": "    fmi2CallbackFunctions cb;\n    fmi2String name;",
        "LOG_ERROR": '    if (s->cb.logger) s->cb.logger(s->cb.componentEnvironment, s->name, '
                     'fmi2Error,\n                                   "error", "%s", message);'},
    3: {"API_FIELDS": "    fmi3InstanceEnvironment env;\n    fmi3LogMessageCallback log;",
        "LOG_ERROR": '    if (s->log) s->log(s->env, fmi3Error, "error", message);'},
}


# What a controller's name may keep in the C source's opening comment: anything else (a
# backslash splices lines before comments end, '*/' ends the comment, '??/' is a trigraph,
# control characters and newlines) becomes '_', so a name never reaches the compiler as code.
_COMMENT_UNSAFE = re.compile(r"[^A-Za-z0-9 ._+:-]")


def _comment_text(name: str) -> str:
    return _COMMENT_UNSAFE.sub("_", name)


def c_source(law: DiscreteLaw, ident: str, guid: str, *, fmi_version: int = 2) -> str:
    """The FMU's C source (one file): the controller and the FMI 2.0 or 3.0 API."""
    arrays = "\n".join(_c_array(f"{k}{i + 1}", getattr(law, k)[i])
                       for i in range(2) for k in "ABCD")
    masses = law.vertex_sprung_mass_kg or (1.0, 2.0)
    period = law.period_s or 0.0
    fill = {"NAME": _comment_text(law.name), "TOOL": _GENERATION_TOOL,
            "PERIOD_TEXT": f"{period!r} s" if period else "any length",
            "N": str(law.order), "P": str(law.inputs),
            "SCHEDULED": "1" if law.vertex_sprung_mass_kg else "0", "PERIOD": repr(period),
            "GUID": guid, "ARRAYS": arrays, "M0": repr(masses[0]), "M1": repr(masses[1]),
            "DEFAULT_MASS": repr(float(law.default_mass_kg)), "OUTPUT_VR": str(_OUTPUT_VR),
            "MASS_VR": str(_MASS_VR), "TIME_VR": str(_TIME_VR), "V": str(fmi_version),
            "FMI_VERSION": f"{fmi_version}.0", **_API[fmi_version]}
    if fmi_version == 3:
        fill["FMI3_STUBS"] = _fmi3_stubs()
    source = _C_CORE + (_C_FMI2 if fmi_version == 2 else _C_FMI3)
    return re.sub(r"@([A-Z_0-9]+)@", lambda m: fill[m.group(1)], source)


def model_description(law: DiscreteLaw, ident: str, guid: str, *, description: str,
                      fmi_version: int = 2) -> str:
    """modelDescription.xml (FMI 2.0 or 3.0 co-simulation) of an exported controller."""
    if fmi_version == 3:
        return _model_description_3(law, ident, guid, description=description)
    p = law.inputs
    inputs = "\n".join(
        f'    <ScalarVariable name="y{i + 1}" valueReference="{i + 1}" causality="input" '
        f'variability="continuous" description="measurement y = C_y x, row {i + 1}">\n'
        f'      <Real start="0"/>\n    </ScalarVariable>' for i in range(p))
    scheduled = law.vertex_sprung_mass_kg is not None
    mass = (f'    <ScalarVariable name="{_MASS_PARAMETER}" valueReference="{_MASS_VR}" '
            f'causality="parameter" variability="fixed" initial="exact" description="the '
            f'sprung mass the gains are scheduled on (vertices '
            f'{law.vertex_sprung_mass_kg[0]:g} and {law.vertex_sprung_mass_kg[1]:g} kg)">\n'
            f'      <Real start="{law.default_mass_kg!r}" unit="kg"/>\n    </ScalarVariable>'
            if scheduled else "")
    # Variables are indexed from 1 in the order listed: the output first, then y, the mass.
    dependencies = " ".join(str(i + 2) for i in range(p))
    initial = dependencies + (f" {p + 2}" if scheduled else "")
    experiment = (f'  <DefaultExperiment startTime="0" stepSize="{law.period_s!r}"/>\n'
                  if law.period_s else "")
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName={quoteattr(law.name)} guid="{guid}"
  description={quoteattr(description)} generationTool="{_GENERATION_TOOL}"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{ident}" canHandleVariableCommunicationStepSize="{
      'false' if law.period_s else 'true'}" canNotUseMemoryManagementFunctions="true">
    <SourceFiles>
      <File name="{ident}.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
  </UnitDefinitions>
{experiment}  <ModelVariables>
    <ScalarVariable name="{_OUTPUT_NAME}" valueReference="{_OUTPUT_VR}" causality="output" variability="{
        'continuous' if law.period_s is None else 'discrete'}" description="actuator force">
      <Real unit="N"/>
    </ScalarVariable>
{inputs}
{mass}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies="{dependencies}"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1" dependencies="{initial}"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def _model_description_3(law: DiscreteLaw, ident: str, guid: str, *, description: str) -> str:
    """modelDescription.xml of FMI 3.0: the same variables (value references, not indices,
    name the dependencies) and the independent variable time FMI 3.0 requires."""
    p = law.inputs
    scheduled = law.vertex_sprung_mass_kg is not None
    inputs = "\n".join(
        f'    <Float64 name="y{i + 1}" valueReference="{i + 1}" causality="input" '
        f'variability="continuous" start="0" description="measurement y = C_y x, row {i + 1}"/>'
        for i in range(p))
    mass = (f'    <Float64 name="{_MASS_PARAMETER}" valueReference="{_MASS_VR}" '
            f'causality="parameter" variability="fixed" start="{law.default_mass_kg!r}" '
            f'unit="kg" description="the sprung mass the gains are scheduled on"/>'
            if scheduled else "")
    dependencies = " ".join(str(i + 1) for i in range(p))
    initial = dependencies + (f" {_MASS_VR}" if scheduled else "")
    experiment = (f'  <DefaultExperiment startTime="0" stepSize="{law.period_s!r}"/>\n'
                  if law.period_s else "")
    variability = "continuous" if law.period_s is None else "discrete"
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName={quoteattr(law.name)}
  instantiationToken="{guid}" description={quoteattr(description)}
  generationTool="{_GENERATION_TOOL}" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="{ident}" canHandleVariableCommunicationStepSize="{
      'false' if law.period_s else 'true'}"/>
  <UnitDefinitions>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
{experiment}  <ModelVariables>
    <Float64 name="time" valueReference="{_TIME_VR}" causality="independent"
      variability="continuous" unit="s"/>
    <Float64 name="{_OUTPUT_NAME}" valueReference="{_OUTPUT_VR}" causality="output" variability="{
        variability}" unit="N" description="actuator force"/>
{inputs}
{mass}
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="{_OUTPUT_VR}" dependencies="{dependencies}"/>
    <InitialUnknown valueReference="{_OUTPUT_VR}" dependencies="{initial}"/>
  </ModelStructure>
</fmiModelDescription>
"""


def _fmi_headers_dir() -> Path:
    """The FMI 2.0/3.0 C headers fmpy ships (BSD-2, Modelica Association)."""
    try:
        import fmpy
    except ImportError:
        raise InputError("compiling an FMU needs the FMI headers of fmpy: pip install "
                         "'suspension-validation[fmu]'") from None
    return Path(fmpy.__file__).parent / "c-code"


def _platform_folder() -> str:
    """The FMI 2.0 binaries folder of this platform (linux64, darwin64, win64)."""
    import platform
    import sys

    bits = "64" if sys.maxsize > 2**32 else "32"
    system = {"Linux": "linux", "Darwin": "darwin", "Windows": "win"}.get(platform.system())
    if system is None or platform.machine().lower() not in ("x86_64", "amd64", "arm64",
                                                            "aarch64"):
        raise InputError(f"no FMI 2.0 platform name for {platform.system()} "
                         f"{platform.machine()}")
    return system + bits


def compile_binary(source: str, ident: str) -> bytes:
    """Compile one C source file into a shared library with gcc (no contraction: see the
    module docstring); InputError with gcc's first error line if it fails."""
    compiler = shutil.which("gcc") or shutil.which("cc")
    if compiler is None:
        raise InputError("--binary: no C compiler (gcc or cc) on PATH")
    with tempfile.TemporaryDirectory(prefix="fmu-build-") as tmp:
        src, lib = Path(tmp) / f"{ident}.c", Path(tmp) / f"{ident}.so"
        src.write_text(source, encoding="utf-8")
        command = [compiler, "-shared", "-fPIC", "-O2", "-ffp-contract=off", "-std=c99",
                   "-I", str(_fmi_headers_dir()), str(src), "-o", str(lib), "-lm"]
        done = subprocess.run(command, capture_output=True, text=True, timeout=120)
        if done.returncode != 0:
            first = next((line for line in done.stderr.splitlines() if ": error:" in line),
                         done.stderr.strip()[:200])
            raise InputError(f"compiling the FMU's C source failed: {first}")
        return lib.read_bytes()


def fmu_bytes(xml: str, ident: str, source: str, *, binary: bytes | None = None,
              fmi_version: int = 2) -> bytes:
    """The .fmu zip: modelDescription.xml, sources/<ident>.c and, if given, the binary."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", xml)
        z.writestr(f"sources/{ident}.c", source)
        if fmi_version == 3:
            z.writestr("sources/buildDescription.xml", _BUILD_DESCRIPTION.format(ident=ident))
        if binary is not None:
            folder = _platform_folder() if fmi_version == 2 else _platform_tuple()
            z.writestr(f"binaries/{folder}/{ident}.so", binary)
    return buffer.getvalue()


_BUILD_DESCRIPTION = """<?xml version="1.0" encoding="UTF-8"?>
<fmiBuildDescription fmiVersion="3.0">
  <BuildConfiguration modelIdentifier="{ident}">
    <SourceFileSet language="C99">
      <SourceFile name="{ident}.c"/>
    </SourceFileSet>
  </BuildConfiguration>
</fmiBuildDescription>
"""


def _platform_tuple() -> str:
    import platform

    machine = platform.machine().lower().replace("amd64", "x86_64").replace("arm64", "aarch64")
    return f"{machine}-{platform.system().lower()}"


@dataclass(frozen=True)
class Exported:
    """What `export_fmu` wrote: the FMU's path, its modelIdentifier, the mapping of the
    controller file of kind fmu that runs it (designer.controllers; written to `mapping_path`
    if one was given), the law it computes and fmpy's validation problems (none)."""

    path: Path
    model_identifier: str
    mapping: dict[str, Any]
    mapping_path: Path | None
    law: DiscreteLaw
    has_binary: bool
    fmi_version: int = 2


def _validation_problems(data: bytes) -> list[str]:
    """fmpy.validation.validate_fmu of an FMU's bytes (its modelDescription.xml against the
    schema, variable names, model structure, start values, units)."""
    from fmpy.validation import validate_fmu

    with tempfile.TemporaryDirectory(prefix="fmu-check-") as tmp:
        path = Path(tmp) / "check.fmu"
        path.write_bytes(data)
        return validate_fmu(str(path))


def export_fmu(spec: Any, path: str | os.PathLike, *, control_period_s: float | None = None,
               mass_kg: float | None = None, binary: bool = False,
               identifier: str | None = None,
               mapping_path: str | os.PathLike | None = None, fmi_version: int = 2
               ) -> Exported:
    """Write `spec` (static Gains or an LTIController) as an FMI 2.0 co-simulation FMU at
    `path`, with a gcc-built binary for this platform if `binary`, and the controller file of
    kind fmu that maps it at `mapping_path` (if given; its "fmu" is the FMU's path relative to
    the mapping's folder). The FMU is checked by fmpy's validator before anything is written
    (InputError listing the problems: an exporter bug, never a partial file); each file is
    written atomically (suite.files.write_bytes) and only the paths given are written."""
    law = discrete_law(spec, control_period_s=control_period_s, mass_kg=mass_kg)
    ident = identifier or _model_identifier(law.name)
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,63}", ident):
        raise InputError(f"model identifier {ident!r} must be a C identifier (letters, digits "
                         f"and _, at most 64)")
    if fmi_version not in (2, 3):
        raise InputError(f"FMI version must be 2 or 3, got {fmi_version!r}")
    guid = _guid(law, ident)
    source = c_source(law, ident, guid, fmi_version=fmi_version)
    kind = "static K(alpha)" if law.period_s is None else "linear controller"
    xml = model_description(law, ident, guid, description=f"{kind} {law.name!r} of the "
                            f"suspension suite: u = C x_c + D y", fmi_version=fmi_version)
    data = fmu_bytes(xml, ident, source, fmi_version=fmi_version,
                     binary=compile_binary(source, ident) if binary else None)
    problems = _validation_problems(data)
    if problems:
        raise InputError(f"the exported FMU fails fmpy's validation ({len(problems)} "
                         f"problem(s)): {problems[0]}")
    mapping: dict[str, Any] = {
        "kind": "fmu", "name": law.name,
        "fmu": (os.path.relpath(os.path.realpath(path),
                                os.path.dirname(os.path.realpath(mapping_path)))
                if mapping_path is not None else Path(path).name),
        "C_y": np.asarray(law.C_y).tolist(),
        "inputs": [f"y{i + 1}" for i in range(law.inputs)], "output": _OUTPUT_NAME}
    if law.period_s is not None:
        mapping["control_period_s"] = law.period_s
    if law.vertex_sprung_mass_kg is not None:
        mapping["scheduling_parameter"] = _MASS_PARAMETER
    vehicle = getattr(spec, "extra", {}).get("vehicle")
    if vehicle is not None:
        mapping["vehicle"] = vehicle
    files.write_bytes(path, data)
    if mapping_path is not None:
        files.write_json(mapping_path, mapping)
    return Exported(Path(path), ident, mapping,
                    None if mapping_path is None else Path(mapping_path), law, binary,
                    fmi_version)


# -- running an FMU ----------------------------------------------------------------------------


def _require_fmpy(where: str):
    try:
        import fmpy  # noqa: F401
    except ImportError:
        raise InputError(f"{where}: running an FMU needs fmpy: pip install "
                         f"'suspension-validation[fmu]'") from None


# The FMUs this process has unpacked, by (path, sha256): each is extracted once, into a
# temporary folder removed when the process ends (nothing is left in the user's folders).
_UNPACKED: dict[tuple[str, str], Path] = {}
_TEMP_ROOT: list[tempfile.TemporaryDirectory] = []


def _temp_root() -> Path:
    if not _TEMP_ROOT:
        _TEMP_ROOT.append(tempfile.TemporaryDirectory(prefix="suite-fmu-"))
        atexit.register(_TEMP_ROOT[0].cleanup)
    return Path(_TEMP_ROOT[0].name)


@dataclass(frozen=True)
class Variable:
    """One variable of an FMU's modelDescription: name, value reference, causality, type."""

    name: str
    value_reference: int
    causality: str
    type: str


@dataclass(frozen=True)
class FmuProgram:
    """An FMU the user named, read and checked: its path, sha256 when it was named, FMI
    version, co-simulation model identifier, GUID and variables. `instance()` loads its binary
    (in each process that runs it, once) and instantiates it."""

    path: str
    sha256: str
    fmi_version: str
    model_identifier: str
    guid: str
    variables: tuple[Variable, ...]

    def variable(self, name: str, causality: tuple[str, ...], where: str) -> Variable:
        """The variable `name` of one of the `causality`s and type Real/Float64, or InputError
        naming `where` and what the FMU has."""
        for v in self.variables:
            if v.name == name:
                if v.causality not in causality or v.type not in ("Real", "Float64"):
                    raise InputError(f"{where}: FMU variable {name!r} is a {v.causality} "
                                     f"{v.type}, not a {' or '.join(causality)} real")
                return v
        have = [v.name for v in self.variables if v.causality in causality]
        shown = ", ".join(repr(n) for n in have[:12]) + (", ..." if len(have) > 12 else "")
        raise InputError(f"{where}: the FMU has no {'/'.join(causality)} variable {name!r} "
                         f"(its {'/'.join(causality)} variables: {shown or 'none'})")

    def unpacked(self) -> Path:
        key = (self.path, self.sha256)
        folder = _UNPACKED.get(key)
        if folder is None:
            data = files.read_bytes(self.path, what="FMU", max_bytes=_MAX_FMU_BYTES)
            if hashlib.sha256(data).hexdigest() != self.sha256:
                raise InputError(f"FMU {self.path!r} changed since it was named")
            folder = Path(tempfile.mkdtemp(dir=_temp_root()))
            _extract(data, folder, self.path)
            _UNPACKED[key] = folder
        return folder


def _extract(data: bytes, folder: Path, path: str) -> None:
    """Unzip an FMU into `folder`, refusing members that would land outside it."""
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            for member in z.namelist():
                target = (folder / member).resolve()
                if not target.is_relative_to(folder.resolve()):
                    raise InputError(f"FMU {path!r}: member {member!r} lies outside the FMU")
            z.extractall(folder)
    except zipfile.BadZipFile as exc:
        raise InputError(f"FMU {path!r} is not a zip file ({exc})") from None


def read_fmu(path: str | os.PathLike, *, where: str) -> FmuProgram:
    """Read and check an FMU file the user named: a zip with an FMI 2.0 or 3.0 co-simulation
    modelDescription.xml. InputError naming `where` otherwise."""
    _require_fmpy(where)
    from fmpy import read_model_description

    resolved = Path(path).resolve()
    data = files.read_bytes(resolved, what=f"{where}: FMU", max_bytes=_MAX_FMU_BYTES)
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            description = z.getinfo("modelDescription.xml").file_size
            unpacked = sum(info.file_size for info in z.infolist())
    except (zipfile.BadZipFile, KeyError):
        raise InputError(f"{where}: {str(path)!r} is not an FMU (a zip file with a "
                         f"modelDescription.xml)") from None
    if description > _MAX_MODEL_DESCRIPTION_BYTES or unpacked > _MAX_FMU_UNPACKED_BYTES:
        raise InputError(f"{where}: {str(path)!r} unpacks to {unpacked} bytes (its "
                         f"modelDescription.xml {description}), above the caps of "
                         f"{_MAX_FMU_UNPACKED_BYTES} and {_MAX_MODEL_DESCRIPTION_BYTES} bytes")
    try:
        md = read_model_description(io.BytesIO(data), validate=False)
    except Exception as exc:  # fmpy raises many kinds for a malformed description
        raise InputError(f"{where}: {str(path)!r}: its modelDescription.xml cannot be read "
                         f"({type(exc).__name__}: {str(exc).splitlines()[0][:160] if str(exc) else ''})"
                         ) from None
    if md.fmiVersion not in ("2.0", "3.0"):
        raise InputError(f"{where}: FMI {md.fmiVersion} is not supported (FMI 2.0 or 3.0 "
                         f"co-simulation)")
    if md.coSimulation is None:
        raise InputError(f"{where}: {str(path)!r} is not a co-simulation FMU")
    import fmpy

    ident = md.coSimulation.modelIdentifier
    folder = fmpy.platform if md.fmiVersion == "2.0" else fmpy.platform_tuple
    binary = f"binaries/{folder}/{ident}{fmpy.sharedLibraryExtension}"
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        if binary not in z.namelist():
            raise InputError(f"{where}: {str(path)!r} has no binary for this platform "
                             f"({binary}); build it from its sources first (an FMU of "
                             f"designer export-fmu: --binary)")
    variables = tuple(Variable(v.name, int(v.valueReference), v.causality, v.type)
                      for v in md.modelVariables)
    return FmuProgram(str(resolved), hashlib.sha256(data).hexdigest(), md.fmiVersion,
                      ident, md.guid, variables)


# The status codes of FMI 2.0 and 3.0 (same numbers), by name for the messages.
_STATUS = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}


class FmuInstance:
    """One instance of an FMU stepped as a controller: `reset()` (re)instantiates and
    initialises it (setting the scheduling parameter, if mapped, to the scheduling mass);
    `step(t_s, y)` sets the inputs to y, reads the output u and does one step of the control
    period. Every FMI call's status is checked: anything but OK or Warning is a
    ControllerError naming the function, the status and the FMU's last log message
    (designer.controllers.checked_call adds the controller and the step: exit 4). Calls go to
    the binary through ctypes arrays made once (fmpy's wrappers build lists at every call)."""

    def __init__(self, program: FmuProgram, *, inputs: tuple[int, ...], output: int,
                 period_s: float, parameter: tuple[int, float] | None, name: str):
        self.program, self.period_s, self.parameter = program, period_s, parameter
        self._name = name
        self._fmu: Any = None
        self._log: list[str] = []
        self._n = len(inputs)
        self._in_vr = (ctypes.c_uint * self._n)(*inputs)
        self._in = (ctypes.c_double * self._n)()
        self._out_vr = (ctypes.c_uint * 1)(output)
        self._out = (ctypes.c_double * 1)()
        self._three = program.fmi_version == "3.0"

    def _check(self, function: str, status: int) -> None:
        if status > 1:
            last = f"; the FMU logged: {self._log[-1]}" if self._log else ""
            raise ControllerError(f"{function} returned {_STATUS.get(status, status)}{last}")

    def _logger(self, *args) -> None:
        # FMI 2: (env, instance, status, category, message); FMI 3: (env, status, category,
        # message). Keep the last line for the error message.
        message = args[-1]
        if isinstance(message, bytes):
            message = message.decode("utf-8", "replace")
        self._log[:] = [str(message).strip().splitlines()[0][:200] if message else ""]

    def _instantiate(self) -> None:
        folder = self.program.unpacked()
        if self._three:
            from fmpy.fmi3 import FMU3Slave

            fmu = FMU3Slave(guid=self.program.guid, unzipDirectory=str(folder),
                            modelIdentifier=self.program.model_identifier,
                            instanceName=self._name)
            fmu.instantiate(visible=False, loggingOn=False, logMessage=lambda env, status,
                            category, message: self._logger(message))
        else:
            from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
            from fmpy.fmi2 import defaultCallbacks as default

            fmu = FMU2Slave(guid=self.program.guid, unzipDirectory=str(folder),
                            modelIdentifier=self.program.model_identifier,
                            instanceName=self._name)
            from fmpy.logging import addLoggerProxy

            callbacks = fmi2CallbackFunctions()
            callbacks.logger = fmi2CallbackLoggerTYPE(
                lambda env, instance, status, category, message: self._logger(message))
            callbacks.allocateMemory = default.allocateMemory
            callbacks.freeMemory = default.freeMemory
            # The logger's message is a printf format whose arguments ctypes cannot pass:
            # fmpy's native proxy formats it first.
            addLoggerProxy(ctypes.byref(callbacks))
            self._callbacks = callbacks
            fmu.instantiate(visible=False, callbacks=callbacks, loggingOn=False)
        self._fmu = fmu
        f = fmu._functions
        if self._three:
            self._set, self._get = f["fmi3SetFloat64"], f["fmi3GetFloat64"]
            self._do_step = f["fmi3DoStep"]
            self._flags = [ctypes.c_bool() for _ in range(3)]
            self._last = ctypes.c_double()
        else:
            self._set, self._get, self._do_step = (f["fmi2SetReal"], f["fmi2GetReal"],
                                                   f["fmi2DoStep"])

    def _free(self) -> None:
        if self._fmu is not None:
            fmu, self._fmu = self._fmu, None
            try:
                fmu.terminate()
            except Exception:  # an instance that failed may refuse to terminate; free it
                pass
            fmu.freeInstance()

    def reset(self) -> None:
        from fmpy.fmi1 import FMICallException

        self._free()
        self._log.clear()
        try:
            self._instantiate()
            fmu = self._fmu
            if self._three:
                fmu.enterInitializationMode(startTime=0.0)
                if self.parameter is not None:
                    fmu.setFloat64([self.parameter[0]], [self.parameter[1]])
            else:
                fmu.setupExperiment(startTime=0.0)
                if self.parameter is not None:
                    fmu.setReal([self.parameter[0]], [self.parameter[1]])
                fmu.enterInitializationMode()
            fmu.exitInitializationMode()
        except FMICallException as exc:
            raise ControllerError(f"{exc.function} returned {_STATUS.get(exc.status, exc.status)}"
                           + (f"; the FMU logged: {self._log[-1]}" if self._log else "")
                           ) from None
        except ControllerError:
            raise
        except Exception as exc:
            raise ControllerError(f"instantiating it failed ({type(exc).__name__}: "
                           f"{str(exc).splitlines()[0][:160] if str(exc) else ''})") from None

    def step(self, t_s: float, y: np.ndarray) -> float:
        if self._fmu is None:
            raise ControllerError("step before reset")
        c = self._fmu.component
        values = self._in
        for i in range(self._n):
            values[i] = y[i]
        name = "fmi3" if self._three else "fmi2"
        if self._three:
            self._check("fmi3SetFloat64", self._set(c, self._in_vr, self._n, values, self._n))
            self._check("fmi3GetFloat64", self._get(c, self._out_vr, 1, self._out, 1))
            u = self._out[0]
            flags = self._flags
            self._check("fmi3DoStep", self._do_step(
                c, ctypes.c_double(t_s), ctypes.c_double(self.period_s), ctypes.c_bool(True),
                ctypes.byref(flags[0]), ctypes.byref(flags[1]), ctypes.byref(flags[2]),
                ctypes.byref(self._last)))
            if flags[1].value:
                raise ControllerError("fmi3DoStep asked to terminate the simulation")
        else:
            self._check(f"{name}SetReal", self._set(c, self._in_vr, self._n, values))
            self._check(f"{name}GetReal", self._get(c, self._out_vr, 1, self._out))
            u = self._out[0]
            self._check(f"{name}DoStep", self._do_step(c, t_s, self.period_s, 1))
        return u

    def __del__(self) -> None:
        try:
            self._free()
        except Exception:
            pass

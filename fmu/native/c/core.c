/* core.c: the FMI-version-neutral behaviour of a native Duet FMU (core.h, and the Python
 * docstring of fmu/native/__init__.py for the semantics). model.h is generated per FMU: the
 * variable table, start values, and how the law's casadi Function (law.c, law.h) is fed. */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core.h"
#include "law.h"

typedef struct {
    int type, causality, tunable, store;
    const char *name;
    const char *const *choices;
    int nchoices;
} duet_var;

enum { DUET_PARAMETER, DUET_INPUT, DUET_OUTPUT };

#include "model.h"

#define DUET_CAT_(a, b) a##b
#define DUET_CAT(a, b) DUET_CAT_(a, b)
#define LAW(suffix) DUET_CAT(DUET_LAW, suffix)

static const char *const TYPE_NAMES[] = {"real", "integer", "boolean", "string"};
static const char *const MODE_NAMES[] = {"instantiated", "initialization mode", "step mode",
                                         "terminated"};

/* Everything the next step depends on: an FMU state is a copy of this. */
typedef struct {
    double r[DUET_NR];
    int32_t n[DUET_NN];
    double x[DUET_NX];
    double time;
    int32_t mode;
} duet_values;

struct duet_instance {
    char name[128];
    duet_log_fn log;
    void *env;
    duet_values v;
    int failed, mem;
    const casadi_real **arg;
    casadi_real **res;
    casadi_int *iw;
    casadi_real *w;
    double cvt[DUET_NCVT];
    double out[DUET_NOUT];
};

typedef struct {
    char magic[8];
    char token[64];
    uint64_t size;
} duet_header;

static const char MAGIC[8] = {'D', 'U', 'E', 'T', 'N', 'F', 'S', '1'};

static void say(duet_log_fn log, void *env, const char *name, const char *msg) {
    if (log) log(env, name, DUET_ERROR, msg);
}

int duet_fail(duet_instance *c, const char *fmt, ...) {
    char msg[1024];
    int k = snprintf(msg, sizeof msg, "%s: ", DUET_MODEL_NAME);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg + k, sizeof msg - (size_t)k, fmt, ap);
    va_end(ap);
    c->failed = 1;
    say(c->log, c->env, c->name, msg);
    return DUET_ERROR;
}

static void start_values(duet_instance *c) {
    memset(&c->v, 0, sizeof c->v);
    memcpy(c->v.r, DUET_R_START, sizeof c->v.r);
    memcpy(c->v.n, DUET_N_START, sizeof c->v.n);
    memcpy(c->v.x, DUET_X_START, sizeof c->v.x);
    c->v.mode = DUET_INSTANTIATED;
    c->failed = 0;
}

/* Number of nonzeros of a casadi sparsity (its compact form [nrow, ncol, 1] is dense). */
static casadi_int nnz_of(const casadi_int *sp) {
    return sp[2] == 1 ? sp[0] * sp[1] : sp[2 + sp[1]];
}

static int check_law(duet_instance *c) {
    casadi_int sz_arg, sz_res, sz_iw, sz_w, i;
    if (LAW(_n_in)() != DUET_N_IN || LAW(_n_out)() != DUET_N_OUT)
        return duet_fail(c, "the generated law has other inputs or outputs than its table");
    for (i = 0; i < DUET_N_IN; i++) {
        const casadi_int *sp = LAW(_sparsity_in)(i);
        if (nnz_of(sp) != sp[0] * sp[1] || nnz_of(sp) != DUET_NNZ_IN[i])
            return duet_fail(c, "input %d of the generated law is not dense as declared", (int)i);
    }
    for (i = 0; i < DUET_N_OUT; i++) {
        const casadi_int *sp = LAW(_sparsity_out)(i);
        if (nnz_of(sp) != sp[0] * sp[1] || nnz_of(sp) != DUET_NNZ_OUT[i])
            return duet_fail(c, "output %d of the generated law is not dense as declared",
                             (int)i);
    }
    if (LAW(_work)(&sz_arg, &sz_res, &sz_iw, &sz_w))
        return duet_fail(c, "the generated law gives no work sizes");
    c->arg = calloc((size_t)(sz_arg > DUET_N_IN ? sz_arg : DUET_N_IN), sizeof *c->arg);
    c->res = calloc((size_t)(sz_res > DUET_N_OUT ? sz_res : DUET_N_OUT), sizeof *c->res);
    c->iw = calloc((size_t)(sz_iw > 0 ? sz_iw : 1), sizeof *c->iw);
    c->w = calloc((size_t)(sz_w > 0 ? sz_w : 1), sizeof *c->w);
    if (!c->arg || !c->res || !c->iw || !c->w) return duet_fail(c, "out of memory");
    c->mem = LAW(_checkout)();
    if (c->mem < 0) return duet_fail(c, "no memory for the generated law");
    duet_bind(c->arg, c->res, c->v.r, c->v.x, c->cvt, c->out);
    return DUET_OK;
}

duet_instance *duet_new(const char *name, const char *token, duet_log_fn log, void *env) {
    char msg[512];
    duet_instance *c;
    if (!token || strcmp(token, DUET_TOKEN) != 0) {
        snprintf(msg, sizeof msg, "%s: instantiation token %s is not this FMU's %s",
                 DUET_MODEL_NAME, token ? token : "(null)", DUET_TOKEN);
        say(log, env, name ? name : "", msg);
        return NULL;
    }
    c = calloc(1, sizeof *c);
    if (!c) {
        say(log, env, name ? name : "", DUET_MODEL_NAME ": out of memory");
        return NULL;
    }
    snprintf(c->name, sizeof c->name, "%s", name ? name : "");
    c->log = log;
    c->env = env;
    c->mem = -1;
    LAW(_incref)();
    start_values(c);
    if (check_law(c) != DUET_OK) {
        duet_free(c);
        return NULL;
    }
    return c;
}

void duet_free(duet_instance *c) {
    if (!c) return;
    if (c->mem >= 0) LAW(_release)(c->mem);
    LAW(_decref)();
    free(c->arg);
    free(c->res);
    free(c->iw);
    free(c->w);
    free(c);
}

int duet_mode(const duet_instance *c) { return c->v.mode; }

double duet_time(const duet_instance *c) { return c->v.time; }

int duet_reset(duet_instance *c) {
    start_values(c);
    return DUET_OK;
}

int duet_enter_init(duet_instance *c, double start_time) {
    if (c->failed) return duet_fail(c, "enterInitializationMode after a failure");
    if (c->v.mode != DUET_INSTANTIATED)
        return duet_fail(c, "enterInitializationMode in %s (only right after instantiation)",
                         MODE_NAMES[c->v.mode]);
    if (!isnan(start_time)) {
        if (!isfinite(start_time)) return duet_fail(c, "start time %g is not finite", start_time);
        c->v.time = start_time;
    }
    c->v.mode = DUET_INIT;
    return DUET_OK;
}

static double period(const duet_instance *c) {
#if DUET_PERIOD_STORE >= 0
    return c->v.r[DUET_PERIOD_STORE];
#else
    (void)c;
    return DUET_PERIOD_CONST;
#endif
}

int duet_exit_init(duet_instance *c) {
    double p = period(c);
    if (c->failed) return duet_fail(c, "exitInitializationMode after a failure");
    if (c->v.mode != DUET_INIT)
        return duet_fail(c, "exitInitializationMode in %s (only in initialization mode)",
                         MODE_NAMES[c->v.mode]);
    if (!(isfinite(p) && p > 0)) return duet_fail(c, "the period must be positive, got %g s", p);
    c->v.mode = DUET_STEP;
    return DUET_OK;
}

int duet_terminate(duet_instance *c) {
    if (c->v.mode != DUET_INIT && c->v.mode != DUET_STEP)
        return duet_fail(c, "terminate in %s", MODE_NAMES[c->v.mode]);
    c->v.mode = DUET_TERMINATED;
    return DUET_OK;
}

static int law_step(duet_instance *c) {
    int bad;
    duet_convert(c->cvt, c->v.n);
    if (DUET_LAW(c->arg, c->res, c->iw, c->w, c->mem) != 0)
        return duet_fail(c, "the law's step function returned an error");
    bad = duet_scatter(c->out, c->v.r, c->v.x);
    if (bad >= 0) return duet_fail(c, "the step gave a non-finite %s", DUET_OUT_NAMES[bad]);
    return DUET_OK;
}

int duet_do_step(duet_instance *c, double t, double h, double *t_end) {
    double p = period(c), k;
    long long i;
    duet_values saved;
    if (c->failed)
        return duet_fail(c, "doStep after a failure (reset the instance or restore a state)");
    if (c->v.mode != DUET_STEP)
        return duet_fail(c, "doStep in %s (only after exitInitializationMode)",
                         MODE_NAMES[c->v.mode]);
    if (!(isfinite(h) && h > 0))
        return duet_fail(c, "communication step must be positive, got h = %.17g s", h);
    if (!isfinite(t)) return duet_fail(c, "communication point %g is not finite", t);
    k = floor(h / p + 0.5);
    if (k < 1 || fabs(h - k * p) > 1e-9)
        return duet_fail(c, "communication step h = %.17g s is not a whole multiple of the "
                            "period %.17g s (within 1 ns)", h, p);
    saved = c->v;
    for (i = 0; i < (long long)k; i++) {
        if (law_step(c) != DUET_OK) {
            c->v = saved;  /* a failed step changes nothing */
            return DUET_ERROR;
        }
    }
    c->v.time = t + h;
    if (t_end) *t_end = c->v.time;
    return DUET_OK;
}

/* -- values ---------------------------------------------------------------------------- */
static const duet_var *lookup(duet_instance *c, unsigned vr, int type, const char *what) {
    const duet_var *v;
    if (vr >= DUET_NV) {
        duet_fail(c, "%s: no variable has value reference %u", what, vr);
        return NULL;
    }
    v = &DUET_VARS[vr];
    if (v->type != type) {
        duet_fail(c, "%s: value reference %u is %s, a %s variable, not a %s", what, vr,
                  v->name, TYPE_NAMES[v->type], TYPE_NAMES[type]);
        return NULL;
    }
    return v;
}

static int readable(duet_instance *c) {
    if (c->v.mode == DUET_INSTANTIATED)
        return duet_fail(c, "get before enterInitializationMode");
    return DUET_OK;
}

static int settable(duet_instance *c, const duet_var *v) {
    if (c->failed)
        return duet_fail(c, "set %s after a failure (reset the instance or restore a state)",
                         v->name);
    if (c->v.mode == DUET_TERMINATED) return duet_fail(c, "set %s after terminate", v->name);
    if (v->causality == DUET_OUTPUT) return duet_fail(c, "%s is an output: it cannot be set",
                                                      v->name);
    if (v->causality == DUET_PARAMETER && !v->tunable && c->v.mode == DUET_STEP)
        return duet_fail(c, "%s is a fixed parameter: set it before exitInitializationMode",
                         v->name);
    return DUET_OK;
}

static int is_time(unsigned vr) {
#if DUET_TIME_VR >= 0
    return vr == (unsigned)DUET_TIME_VR;
#else
    (void)vr;
    return 0;
#endif
}

int duet_get_real(duet_instance *c, unsigned vr, double *value) {
    const duet_var *v;
    if (readable(c) != DUET_OK) return DUET_ERROR;
    if (is_time(vr)) {
        *value = c->v.time;
        return DUET_OK;
    }
    if (!(v = lookup(c, vr, DUET_REAL, "get"))) return DUET_ERROR;
    *value = c->v.r[v->store];
    return DUET_OK;
}

int duet_set_real(duet_instance *c, unsigned vr, double value) {
    const duet_var *v;
    if (is_time(vr))
        return duet_fail(c, "time (value reference %u) cannot be set", vr);
    if (!(v = lookup(c, vr, DUET_REAL, "set")) || settable(c, v) != DUET_OK) return DUET_ERROR;
    if (!isfinite(value)) return duet_fail(c, "%s = %g is not a finite value", v->name, value);
    c->v.r[v->store] = value;
    return DUET_OK;
}

int duet_get_int(duet_instance *c, unsigned vr, int type, int *value) {
    const duet_var *v;
    if (readable(c) != DUET_OK || !(v = lookup(c, vr, type, "get"))) return DUET_ERROR;
    *value = c->v.n[v->store];
    return DUET_OK;
}

int duet_set_int(duet_instance *c, unsigned vr, int type, int value) {
    const duet_var *v;
    if (!(v = lookup(c, vr, type, "set")) || settable(c, v) != DUET_OK) return DUET_ERROR;
    c->v.n[v->store] = type == DUET_BOOLEAN ? value != 0 : value;
    return DUET_OK;
}

int duet_get_string(duet_instance *c, unsigned vr, const char **value) {
    const duet_var *v;
    if (readable(c) != DUET_OK || !(v = lookup(c, vr, DUET_STRING, "get"))) return DUET_ERROR;
    *value = v->choices[c->v.n[v->store]];
    return DUET_OK;
}

int duet_set_string(duet_instance *c, unsigned vr, const char *value) {
    const duet_var *v;
    char known[512] = "";
    int i;
    if (!(v = lookup(c, vr, DUET_STRING, "set")) || settable(c, v) != DUET_OK) return DUET_ERROR;
    for (i = 0; value && i < v->nchoices; i++) {
        if (strcmp(value, v->choices[i]) == 0) {
            c->v.n[v->store] = i;
            return DUET_OK;
        }
    }
    for (i = 0; i < v->nchoices; i++) {
        size_t k = strlen(known);
        snprintf(known + k, sizeof known - k, "%s'%s'", i ? ", " : "", v->choices[i]);
    }
    return duet_fail(c, "%s = '%s' is not one of %s", v->name, value ? value : "(null)", known);
}

/* -- state ----------------------------------------------------------------------------- */
/* An FMU state in memory: the values, and this FMU's token (its address tells a state of
 * this FMU from another one's). */
typedef struct {
    const char *token;
    duet_values v;
} duet_state;

static const char THIS_TOKEN[] = DUET_TOKEN;

void *duet_state_get(duet_instance *c, void *reuse) {
    duet_state *s = reuse ? reuse : malloc(sizeof *s);
    if (!s) {
        duet_fail(c, "out of memory for an FMU state");
        return NULL;
    }
    if (reuse && s->token != THIS_TOKEN) {
        duet_fail(c, "getFMUstate was given a state of another FMU to overwrite");
        return NULL;
    }
    s->token = THIS_TOKEN;
    s->v = c->v;
    return s;
}

int duet_state_set(duet_instance *c, const void *state) {
    const duet_state *s = state;
    if (!s || s->token != THIS_TOKEN)
        return duet_fail(c, "setFMUstate was given no state, or one of another FMU");
    c->v = s->v;
    c->failed = 0;
    return DUET_OK;
}

void duet_state_free(void *state) { free(state); }

size_t duet_state_size(void) { return sizeof(duet_header) + sizeof(duet_values); }

int duet_state_serialize(duet_instance *c, const void *state, unsigned char *out, size_t n) {
    duet_header h;
    if (!state || ((const duet_state *)state)->token != THIS_TOKEN || !out
        || n < duet_state_size())
        return duet_fail(c, "serializeFMUstate: no state of this FMU, or a buffer smaller "
                            "than %zu bytes", duet_state_size());
    memset(&h, 0, sizeof h);
    memcpy(h.magic, MAGIC, sizeof MAGIC);
    snprintf(h.token, sizeof h.token, "%s", DUET_TOKEN);
    h.size = sizeof(duet_values);
    memcpy(out, &h, sizeof h);
    memcpy(out + sizeof h, &((const duet_state *)state)->v, sizeof(duet_values));
    return DUET_OK;
}

static int valid(const unsigned char *bytes) {
    duet_values v;
    int i;
    memcpy(&v, bytes, sizeof v);
    if (v.mode < DUET_INSTANTIATED || v.mode > DUET_TERMINATED) return 0;
    for (i = 0; i < DUET_NV; i++) {
        const duet_var *d = &DUET_VARS[i];
        if (d->type == DUET_STRING && (v.n[d->store] < 0 || v.n[d->store] >= d->nchoices))
            return 0;
    }
    return 1;
}

void *duet_state_deserialize(duet_instance *c, const unsigned char *in, size_t n,
                             void *reuse) {
    duet_header h;
    duet_state *s;
    if (!in || n != duet_state_size()) {
        duet_fail(c, "deserializeFMUstate: %zu bytes, a state of this FMU has %zu", n,
                  duet_state_size());
        return NULL;
    }
    memcpy(&h, in, sizeof h);
    if (memcmp(h.magic, MAGIC, sizeof MAGIC) != 0 || strncmp(h.token, DUET_TOKEN,
                                                             sizeof h.token) != 0
        || h.size != sizeof(duet_values)) {
        duet_fail(c, "deserializeFMUstate: the bytes are not a state of this FMU");
        return NULL;
    }
    if (!valid(in + sizeof h)) {
        duet_fail(c, "deserializeFMUstate: the state's mode or a string's code is corrupt");
        return NULL;
    }
    if (!(s = reuse ? reuse : malloc(sizeof *s))) {
        duet_fail(c, "out of memory for an FMU state");
        return NULL;
    }
    if (reuse && s->token != THIS_TOKEN) {
        duet_fail(c, "deserializeFMUstate was given a state of another FMU to overwrite");
        return NULL;
    }
    s->token = THIS_TOKEN;
    memcpy(&s->v, in + sizeof h, sizeof s->v);
    return s;
}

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

/* casadi's generated C API of one Function, through pointers (the law's and the check's) */
typedef struct {
    const char *what;
    casadi_int n_in, n_out;
    const long long *nnz_in, *nnz_out;
    casadi_int (*get_n_in)(void);
    casadi_int (*get_n_out)(void);
    const casadi_int *(*sparsity_in)(casadi_int);
    const casadi_int *(*sparsity_out)(casadi_int);
    int (*work)(casadi_int *, casadi_int *, casadi_int *, casadi_int *);
    int (*checkout)(void);
    void (*release)(int);
    void (*incref)(void);
    void (*decref)(void);
    int (*eval)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);
} duet_api;

#define DUET_API(F, what, nin, nout, nnz_in, nnz_out)                                      \
    {what, nin, nout, nnz_in, nnz_out, DUET_CAT(F, _n_in), DUET_CAT(F, _n_out),              \
     DUET_CAT(F, _sparsity_in), DUET_CAT(F, _sparsity_out), DUET_CAT(F, _work),              \
     DUET_CAT(F, _checkout), DUET_CAT(F, _release), DUET_CAT(F, _incref),                   \
     DUET_CAT(F, _decref), F}

static const duet_api LAW_API =
    DUET_API(DUET_LAW, "law", DUET_N_IN, DUET_N_OUT, DUET_NNZ_IN, DUET_NNZ_OUT);
#if DUET_HAS_CHECK
static const duet_api CHECK_API = DUET_API(DUET_CHECK, "parameter check", DUET_CHECK_N_IN,
                                           DUET_CHECK_N_OUT, DUET_CHECK_NNZ_IN,
                                           DUET_CHECK_NNZ_OUT);
#endif

/* one instance's use of a Function: its work vectors and checked-out memory */
typedef struct {
    const duet_api *api;
    const casadi_real **arg;
    casadi_real **res;
    casadi_int *iw;
    casadi_real *w;
    int mem;
} duet_fn;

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
    int failed, tuned;
    duet_fn law, check;
    double cvt[DUET_NCVT];
    double out[DUET_NOUT];
    double check_cvt[DUET_CHECK_NCVT];
    double check_out[DUET_CHECK_NOUT];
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

/* A real as the shortest text that reads back as the same double (Python's repr of a float,
 * without its ".0"): "0.0005", not "0.00050000000000000001". */
static const char *duet_real(char *buf, size_t n, double x) {
    char e[40];
    int digits, exp10;
    for (digits = 1; digits < 17; digits++) {
        snprintf(e, sizeof e, "%.*e", digits - 1, x);
        if (strtod(e, NULL) == x) break;
    }
    exp10 = isfinite(x) && x != 0 ? atoi(strchr(e, 'e') + 1) : 0;
    /* as Python: positional from 1e-4 up to 1e16, with at least the integer digits */
    if (exp10 >= -4 && exp10 < 16 && digits < exp10 + 1) digits = exp10 + 1;
    snprintf(buf, n, "%.*g", digits, x);
    return buf;
}

/* "MODEL: message" (the message as it is when it names the model first already) */
int duet_fail(duet_instance *c, const char *fmt, ...) {
    char msg[1024], body[1000];
    size_t len = strlen(DUET_MODEL_NAME);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(body, sizeof body, fmt, ap);
    va_end(ap);
    if (strncmp(body, DUET_MODEL_NAME, len) == 0 && (body[len] == ' ' || body[len] == ':'))
        snprintf(msg, sizeof msg, "%s", body);
    else
        snprintf(msg, sizeof msg, "%s: %s", DUET_MODEL_NAME, body);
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

static int fn_open(duet_instance *c, duet_fn *f, const duet_api *api) {
    casadi_int sz_arg, sz_res, sz_iw, sz_w, i;
    f->api = api;
    api->incref();
    if (api->get_n_in() != api->n_in || api->get_n_out() != api->n_out)
        return duet_fail(c, "the generated %s has other inputs or outputs than its table",
                         api->what);
    for (i = 0; i < api->n_in; i++) {
        const casadi_int *sp = api->sparsity_in(i);
        if (nnz_of(sp) != sp[0] * sp[1] || nnz_of(sp) != api->nnz_in[i])
            return duet_fail(c, "input %d of the generated %s is not dense as declared", (int)i,
                             api->what);
    }
    for (i = 0; i < api->n_out; i++) {
        const casadi_int *sp = api->sparsity_out(i);
        if (nnz_of(sp) != sp[0] * sp[1] || nnz_of(sp) != api->nnz_out[i])
            return duet_fail(c, "output %d of the generated %s is not dense as declared",
                             (int)i, api->what);
    }
    if (api->work(&sz_arg, &sz_res, &sz_iw, &sz_w))
        return duet_fail(c, "the generated %s gives no work sizes", api->what);
    f->arg = calloc((size_t)(sz_arg > api->n_in ? sz_arg : api->n_in), sizeof *f->arg);
    f->res = calloc((size_t)(sz_res > api->n_out ? sz_res : api->n_out), sizeof *f->res);
    f->iw = calloc((size_t)(sz_iw > 0 ? sz_iw : 1), sizeof *f->iw);
    f->w = calloc((size_t)(sz_w > 0 ? sz_w : 1), sizeof *f->w);
    if (!f->arg || !f->res || !f->iw || !f->w) return duet_fail(c, "out of memory");
    f->mem = api->checkout();
    if (f->mem < 0) return duet_fail(c, "no memory for the generated %s", api->what);
    return DUET_OK;
}

static void fn_close(duet_fn *f) {
    if (!f->api) return;
    if (f->mem >= 0) f->api->release(f->mem);
    f->api->decref();
    free(f->arg);
    free(f->res);
    free(f->iw);
    free(f->w);
}

static int fn_eval(duet_instance *c, duet_fn *f) {
    if (f->api->eval(f->arg, f->res, f->iw, f->w, f->mem) != 0)
        return duet_fail(c, "the generated %s returned an error", f->api->what);
    return DUET_OK;
}

static int open_all(duet_instance *c) {
    if (fn_open(c, &c->law, &LAW_API) != DUET_OK) return DUET_ERROR;
    duet_bind(c->law.arg, c->law.res, c->v.r, c->v.x, c->cvt, c->out);
#if DUET_HAS_CHECK
    if (fn_open(c, &c->check, &CHECK_API) != DUET_OK) return DUET_ERROR;
    duet_check_bind(c->check.arg, c->check.res, c->v.r, c->check_cvt, c->check_out);
#endif
    return DUET_OK;
}

/* "MESSAGE, got V" or "MESSAGE, got [v1, v2, ...]" with the n reals from ``store`` (cut
 * with "..." when they do not fit); MESSAGE alone for store < 0. */
static int fail_with_values(duet_instance *c, const char *message, int store, int n,
                            int bracket) {
    char got[512], num[32];
    int j, k = 0;
    if (store < 0) return duet_fail(c, "%s", message);
    for (j = 0; j < n && k < (int)sizeof got - 48; j++)
        k += snprintf(got + k, sizeof got - (size_t)k, "%s%s", j ? ", " : "",
                      duet_real(num, sizeof num, c->v.r[store + j]));
    if (j < n) snprintf(got + k, sizeof got - (size_t)k, ", ...");
    if (!bracket && n == 1) return duet_fail(c, "%s, got %s", message, got);
    return duet_fail(c, "%s, got [%s]", message, got);
}

/* The law's parameter check (NativeLaw.check): the message of the first rule that fails,
 * with the value of the parameter it shows (NativeLaw.check_shows). */
static int check_parameters(duet_instance *c) {
#if DUET_HAS_CHECK
    int i;
    duet_check_convert(c->check_cvt, c->v.n);
    if (fn_eval(c, &c->check) != DUET_OK) return DUET_ERROR;
    for (i = 0; i < DUET_CHECK_N_OUT; i++)
        if (!(c->check_out[i] != 0) || isnan(c->check_out[i]))
            return fail_with_values(c, DUET_CHECK_MESSAGES[i], DUET_CHECK_STORE[i],
                                    DUET_CHECK_SIZE[i], 0);
#endif
    c->tuned = 0;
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
    c->law.mem = c->check.mem = -1;
    start_values(c);
    if (open_all(c) != DUET_OK) {
        duet_free(c);
        return NULL;
    }
    return c;
}

void duet_free(duet_instance *c) {
    if (!c) return;
    fn_close(&c->law);
    fn_close(&c->check);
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

static int law_step(duet_instance *c, double time);

int duet_exit_init(duet_instance *c) {
    double p = period(c);
    char num[32];
    if (c->failed) return duet_fail(c, "exitInitializationMode after a failure");
    if (c->v.mode != DUET_INIT)
        return duet_fail(c, "exitInitializationMode in %s (only in initialization mode)",
                         MODE_NAMES[c->v.mode]);
    if (DUET_HAS_PERIOD && !(isfinite(p) && p > 0))
        return duet_fail(c, "the period must be positive, got %s s",
                         duet_real(num, sizeof num, p));
    if (check_parameters(c) != DUET_OK) return DUET_ERROR;
    /* a law without a period nor states (a function of time) holds y(t_start) from here */
    if (!DUET_HAS_PERIOD && DUET_STATELESS && law_step(c, c->v.time) != DUET_OK)
        return DUET_ERROR;
    c->v.mode = DUET_STEP;
    return DUET_OK;
}

int duet_terminate(duet_instance *c) {
    if (c->v.mode != DUET_INIT && c->v.mode != DUET_STEP)
        return duet_fail(c, "terminate in %s", MODE_NAMES[c->v.mode]);
    c->v.mode = DUET_TERMINATED;
    return DUET_OK;
}

/* The law's input guards (NativeLaw.guards): the message of the first one that refuses the
 * step (a nonzero or NaN flag), with the values of the input it names (cut with "..." when
 * they do not fit). */
static int check_guards(duet_instance *c) {
    int i;
    for (i = 0; i < DUET_N_GUARDS; i++)
        if (c->out[DUET_GUARD_OUT + i] != 0)
            return fail_with_values(c, DUET_GUARD_MESSAGES[i], DUET_GUARD_STORE[i],
                                    DUET_GUARD_SIZE[i], 1);
    return DUET_OK;
}

/* one evaluation of the law at the FMU time ``time`` (its time input, when it has one) */
static int law_step(duet_instance *c, double time) {
    int bad;
    duet_convert(c->cvt, c->v.n);
#if DUET_TIME_CVT >= 0
    c->cvt[DUET_TIME_CVT] = time;
#else
    (void)time;
#endif
    if (fn_eval(c, &c->law) != DUET_OK) return DUET_ERROR;
    if (check_guards(c) != DUET_OK) return DUET_ERROR;
    bad = duet_scatter(c->out, c->v.r, c->v.x);
    if (bad >= 0) return duet_fail(c, "the step gave a non-finite %s", DUET_OUT_NAMES[bad]);
    return DUET_OK;
}

int duet_do_step(duet_instance *c, double t, double h, double *t_end) {
    double p = period(c), k;
    long long i;
    duet_values saved;
    char num[32], num2[32];
    if (c->failed)
        return duet_fail(c, "doStep after a failure (reset the instance or restore a state)");
    if (c->v.mode != DUET_STEP)
        return duet_fail(c, "doStep in %s (only after exitInitializationMode)",
                         MODE_NAMES[c->v.mode]);
    if (!(isfinite(h) && h > 0))
        return duet_fail(c, "communication step must be positive, got h = %s s",
                         duet_real(num, sizeof num, h));
    if (!isfinite(t)) return duet_fail(c, "communication point %g is not finite", t);
    if (DUET_HAS_PERIOD) {
        k = floor(h / p + 0.5);
        if (k < 1 || fabs(h - k * p) > 1e-9)
            return duet_fail(c, "communication step h = %s s is not a whole multiple of the "
                                "period %s s (within 1 ns)", duet_real(num, sizeof num, h),
                             duet_real(num2, sizeof num2, p));
    } else {
        k = 1, p = h;  /* no period: one evaluation at t + h */
    }
    if (c->tuned && check_parameters(c) != DUET_OK) return DUET_ERROR;
    saved = c->v;
    for (i = 0; i < (long long)k; i++) {
        if (law_step(c, i + 1 == (long long)k ? t + h : t + (double)(i + 1) * p) != DUET_OK) {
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
    c->tuned |= v->causality == DUET_PARAMETER;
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
    c->tuned |= v->causality == DUET_PARAMETER;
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
            c->tuned = 1;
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
        duet_fail(c, DUET_GET_STATE " was given a state of another FMU to overwrite");
        return NULL;
    }
    s->token = THIS_TOKEN;
    s->v = c->v;
    return s;
}

int duet_state_set(duet_instance *c, const void *state) {
    const duet_state *s = state;
    if (!s || s->token != THIS_TOKEN)
        return duet_fail(c, DUET_SET_STATE " was given no state, or one of another FMU");
    c->v = s->v;
    c->failed = 0;
    c->tuned = 1;  /* its parameters are checked again before the next step */
    return DUET_OK;
}

void duet_state_free(void *state) { free(state); }

size_t duet_state_size(void) { return sizeof(duet_header) + sizeof(duet_values); }

int duet_state_serialize(duet_instance *c, const void *state, unsigned char *out, size_t n) {
    duet_header h;
    if (!state || ((const duet_state *)state)->token != THIS_TOKEN || !out
        || n < duet_state_size())
        return duet_fail(c, DUET_SERIALIZE_STATE ": no state of this FMU, or a buffer "
                            "smaller than %zu bytes", duet_state_size());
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
        duet_fail(c, DUET_DESERIALIZE_STATE ": %zu bytes, a state of this FMU has %zu", n,
                  duet_state_size());
        return NULL;
    }
    memcpy(&h, in, sizeof h);
    if (memcmp(h.magic, MAGIC, sizeof MAGIC) != 0 || strncmp(h.token, DUET_TOKEN,
                                                             sizeof h.token) != 0
        || h.size != sizeof(duet_values)) {
        duet_fail(c, DUET_DESERIALIZE_STATE ": the bytes are not a state of this FMU");
        return NULL;
    }
    if (!valid(in + sizeof h)) {
        duet_fail(c, DUET_DESERIALIZE_STATE ": the state's mode or a string's code is corrupt");
        return NULL;
    }
    if (!(s = reuse ? reuse : malloc(sizeof *s))) {
        duet_fail(c, "out of memory for an FMU state");
        return NULL;
    }
    if (reuse && s->token != THIS_TOKEN) {
        duet_fail(c, DUET_DESERIALIZE_STATE " was given a state of another FMU to overwrite");
        return NULL;
    }
    s->token = THIS_TOKEN;
    memcpy(&s->v, in + sizeof h, sizeof s->v);
    return s;
}

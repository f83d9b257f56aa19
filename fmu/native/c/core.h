/* core.h: the FMI-version-neutral part of a native Duet FMU (fmu/native/__init__.py).
 *
 * The FMI 2 and FMI 3 entry points (fmi2.c, fmi3.c) forward to these functions; statuses
 * are FMI's numbers (0 OK, 3 Error), which both versions share. A failing call logs its
 * message through the host's logger with the Error status and leaves the instance failed:
 * values may still be read, the instance freed, reset or given a saved state back. */
#ifndef DUET_CORE_H
#define DUET_CORE_H

#include <stddef.h>

#define DUET_OK 0
#define DUET_ERROR 3

enum { DUET_INSTANTIATED, DUET_INIT, DUET_STEP, DUET_TERMINATED };
enum { DUET_REAL, DUET_INTEGER, DUET_BOOLEAN, DUET_STRING };

typedef void (*duet_log_fn)(void *env, const char *instance, int status, const char *msg);
typedef struct duet_instance duet_instance;

duet_instance *duet_new(const char *name, const char *token, duet_log_fn log, void *env);
void duet_free(duet_instance *c);
int duet_fail(duet_instance *c, const char *fmt, ...);
int duet_reset(duet_instance *c);
int duet_enter_init(duet_instance *c, double start_time);
int duet_exit_init(duet_instance *c);
int duet_terminate(duet_instance *c);
int duet_do_step(duet_instance *c, double t, double h, double *t_end);
int duet_mode(const duet_instance *c);
double duet_time(const duet_instance *c);

int duet_get_real(duet_instance *c, unsigned vr, double *value);
int duet_set_real(duet_instance *c, unsigned vr, double value);
int duet_get_int(duet_instance *c, unsigned vr, int type, int *value);
int duet_set_int(duet_instance *c, unsigned vr, int type, int value);
int duet_get_string(duet_instance *c, unsigned vr, const char **value);
int duet_set_string(duet_instance *c, unsigned vr, const char *value);

void *duet_state_get(duet_instance *c, void *reuse);
int duet_state_set(duet_instance *c, const void *state);
void duet_state_free(void *state);
size_t duet_state_size(void);
int duet_state_serialize(duet_instance *c, const void *state, unsigned char *out, size_t n);
void *duet_state_deserialize(duet_instance *c, const unsigned char *in, size_t n,
                             void *reuse);

#endif

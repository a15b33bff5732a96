/* faultmon-client for C and C++ motor controllers.
 *
 * Link libfaultmon_client_c.a (cargo build --release -p faultmon-client-c; it is in
 * target/release/) with -lpthread -ldl -lm, and include this header beside the contract's
 * faultmon.h (crates/faultmon-contract/include). The judgement is faultmon-client's own: the
 * newest state received, OK, from an established publisher, stamped neither in the future nor
 * beyond the timeout. Every call is fail-safe: NULL, a bad name or an error answers "stop".
 * The tests compile and link examples/motor_controller.c against the library (-Werror).
 */
#ifndef FAULTMON_CLIENT_H
#define FAULTMON_CLIENT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "faultmon.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Where faultmon lives. Every field may be NULL: the default (iceoryx2's own config lookup,
 * root path and prefix; node "faultmon"; services under "faultmon/"). Read during the call. */
typedef struct faultmon_domain {
    const char *iceoryx2_config; /* daemon.iceoryx2_config */
    const char *root_path;       /* daemon.iceoryx2_root_path */
    const char *prefix;          /* daemon.iceoryx2_prefix */
    const char *node_name;       /* daemon.node_name */
    const char *service_prefix;  /* daemon.service_prefix */
} faultmon_domain;

/* An open safety client (opaque). One thread at a time. */
typedef struct FaultmonSafety faultmon_safety;

/* Opens the safety state (domain NULL: the defaults). A state older than timeout_ns means the
 * monitor is dead or hung. NULL on failure, with the reason in err (NULL, or err_len bytes). */
faultmon_safety *faultmon_safety_open(const faultmon_domain *domain, uint64_t timeout_ns,
                                      char *err, size_t err_len);

/* Whether motion is allowed at now_ns (faultmon_monotonic_ns()). Call it every control cycle. */
bool faultmon_safety_motion_allowed(faultmon_safety *s, uint64_t now_ns);

/* The newest state received, for its causes; false when none yet. Never means "allowed". */
bool faultmon_safety_latest(const faultmon_safety *s, faultmon_SafetyState *out);

/* Closes the handle (NULL: nothing). */
void faultmon_safety_close(faultmon_safety *s);

/* CLOCK_MONOTONIC in nanoseconds, the clock of every stamp. */
uint64_t faultmon_monotonic_ns(void);

/* A reset request, confirmed within timeout_ns: 1 confirmed (out, when not NULL, gets the
 * state then), 0 not confirmed, -1 an error (reason in err). A person's decision, never a
 * controller's reflex. */
int faultmon_request_reset(const faultmon_domain *domain, uint64_t timeout_ns,
                           faultmon_SafetyState *out, char *err, size_t err_len);

#ifdef __cplusplus
}
#endif

#endif /* FAULTMON_CLIENT_H */

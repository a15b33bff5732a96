/* A motor controller in C, as small as one can be: every control cycle it asks faultmon whether
 * motion is allowed and commands the wheels, or stops them. It prints one line per change
 * ("MOVE" / "STOP", with the causes of the state when it stops), so the integration test
 * examples::the_c_motor_controller_stops_on_a_fault runs it beside the real daemon and a
 * simulated robot, exactly as the Rust example.
 *
 *   cc -std=c11 -Wall -Wextra -Werror -I crates/faultmon-contract/include \
 *      -I crates/faultmon-client-c/include crates/faultmon-client-c/examples/motor_controller.c \
 *      target/release/libfaultmon_client_c.a -lpthread -ldl -lm -o motor_controller
 *   ./motor_controller [ROOT_PATH PREFIX [SECONDS]]
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "faultmon_client.h"

static void command_wheels(double v_m_s, double w_rad_s) {
    /* A real controller writes the wheel velocities to its drives here. */
    (void)v_m_s;
    (void)w_rad_s;
}

static void stop_wheels(void) {
    /* ... and a zero command (or its brake) here. */
}

int main(int argc, char **argv) {
    faultmon_domain domain = {0};
    domain.root_path = argc > 1 ? argv[1] : NULL;
    domain.prefix = argc > 2 ? argv[2] : NULL;
    double run_for_s = argc > 3 ? atof(argv[3]) : -1.0;

    char err[512];
    /* A state older than 100 ms means the monitor is dead or hung: stop. */
    faultmon_safety *safety = faultmon_safety_open(&domain, 100000000u, err, sizeof err);
    if (safety == NULL) {
        fprintf(stderr, "motor_controller: %s\n", err);
        return 69;
    }
    uint64_t start = faultmon_monotonic_ns();
    int moving = -1;
    for (;;) {
        uint64_t now = faultmon_monotonic_ns();
        double t = (double)(now - start) * 1e-9;
        if (run_for_s >= 0.0 && t >= run_for_s) {
            break;
        }
        bool allowed = faultmon_safety_motion_allowed(safety, now);
        if (allowed) {
            command_wheels(0.3, 0.0);
        } else {
            /* No state, FAULT, STALE, a dead monitor, a forged or old state: stop. */
            stop_wheels();
        }
        if (moving != (int)allowed) {
            faultmon_SafetyState s;
            if (!allowed && faultmon_safety_latest(safety, &s)) {
                printf("%.3f STOP state=%u cause=0x%x\n", t, (unsigned)s.state,
                       (unsigned)s.cause);
            } else {
                printf("%.3f %s\n", t, allowed ? "MOVE" : "STOP");
            }
            fflush(stdout);
            moving = (int)allowed;
        }
        struct timespec cycle = {0, 10000000L}; /* the control cycle: 10 ms */
        nanosleep(&cycle, NULL);
    }
    faultmon_safety_close(safety);
    return 0;
}

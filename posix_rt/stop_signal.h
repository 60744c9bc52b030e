/*
 * stop_signal - SIGINT and SIGTERM ask a rig program to stop: the handler only records the
 * signal, which the program's loop reads between two steps (rig_ctrl, hil_plant,
 * hil_lcm_logger).
 */
#ifndef POSIX_RT_STOP_SIGNAL_H
#define POSIX_RT_STOP_SIGNAL_H

#include <stdbool.h>

/*
 * Install the handler for SIGINT and SIGTERM, without SA_RESTART: a blocking call the
 * signal interrupts returns EINTR, so the loop sees the request at once. Cannot fail.
 */
void stop_signal_install(void);

/* True once SIGINT or SIGTERM has arrived (stays true). */
bool stop_signal_requested(void);

/* The signal that asked to stop (SIGINT or SIGTERM), 0 before one arrived. */
int stop_signal_number(void);

#endif /* POSIX_RT_STOP_SIGNAL_H */

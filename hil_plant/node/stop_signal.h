/*
 * stop_signal - SIGINT and SIGTERM ask a HIL program to stop: the handler only sets a flag
 * that the program's loop reads between two steps (hil_plant, hil_lcm_logger).
 */
#ifndef HIL_NODE_STOP_SIGNAL_H
#define HIL_NODE_STOP_SIGNAL_H

#include <stdbool.h>

/*
 * Install the handler for SIGINT and SIGTERM, without SA_RESTART: a blocking call the
 * signal interrupts returns EINTR, so the loop sees the request at once. Cannot fail.
 */
void stop_signal_install(void);

/* True once SIGINT or SIGTERM has arrived (stays true). */
bool stop_signal_requested(void);

#endif /* HIL_NODE_STOP_SIGNAL_H */

/* stop_signal - see stop_signal.h. */
#include "stop_signal.h"

#include <signal.h>
#include <string.h>

static volatile sig_atomic_t g_stop = 0;

static void on_signal(int sig)
{
    g_stop = sig;
}

void stop_signal_install(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    /* sigaction fails only for an invalid signal number or a handler for SIGKILL/SIGSTOP. */
    (void)sigaction(SIGINT, &sa, NULL);
    (void)sigaction(SIGTERM, &sa, NULL);
}

bool stop_signal_requested(void)
{
    return g_stop != 0;
}

int stop_signal_number(void)
{
    return (int)g_stop;
}

/* rt_setup - see rt_setup.h. */
#define _GNU_SOURCE
#include "rt_setup.h"

#include <errno.h>
#include <sched.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>

int rt_setup_realtime(const char *prog, int prio)
{
    int rc = 0;
    const struct sched_param sp = {.sched_priority = prio};
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
        rc = -errno;
        fprintf(stderr,
                "%s: warning: no real-time priority (SCHED_FIFO %d: %s); timing will "
                "jitter more\n",
                prog, prio, strerror(errno));
    }
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
        const int err = errno;
        rc = rc != 0 ? rc : -err;
        fprintf(stderr, "%s: warning: memory not locked (mlockall: %s)\n", prog, strerror(err));
    }
    return rc;
}

int64_t rt_mono_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (int64_t)t.tv_sec * 1000000000LL + t.tv_nsec;
}

int64_t rt_wall_us(void)
{
    struct timespec t;
    clock_gettime(CLOCK_REALTIME, &t);
    return (int64_t)t.tv_sec * 1000000LL + t.tv_nsec / 1000;
}

struct timespec rt_timespec_of(int64_t ns)
{
    return (struct timespec){.tv_sec = (time_t)(ns / 1000000000LL),
                             .tv_nsec = (long)(ns % 1000000000LL)};
}

int rt_sleep_until(int64_t deadline_ns)
{
    const struct timespec ts = rt_timespec_of(deadline_ns);
    const int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
    return rc == 0 ? 0 : -rc;
}

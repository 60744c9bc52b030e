/*
 * rt_setup - what a 1 kHz loop on Linux needs around it: real-time scheduling, locked memory
 * and the monotonic clock in nanoseconds (rig_ctrl, the plant node).
 */
#ifndef POSIX_RT_RT_SETUP_H
#define POSIX_RT_RT_SETUP_H

#include <stdint.h>
#include <time.h>

#define RT_PERIOD_1KHZ_NS 1000000LL /**< [ns] one period of the rig's 1 kHz loops */

/**
 * Ask for SCHED_FIFO at priority prio (1..99) and lock all memory (mlockall, current and
 * future pages). Either may be refused (no privilege): a one-line warning naming prog goes
 * to stderr and the program runs on with normal scheduling.
 * @retval 0 both granted  @retval -errno of the first refusal (-EPERM, -EINVAL, -ENOMEM)
 */
int rt_setup_realtime(const char *prog, int prio);

/** CLOCK_MONOTONIC [ns]. */
int64_t rt_mono_ns(void);

/** CLOCK_REALTIME [us] (the wall time LCM messages and candump logs carry). */
int64_t rt_wall_us(void);

/** A CLOCK_MONOTONIC time [ns] as a timespec for clock_nanosleep(TIMER_ABSTIME). */
struct timespec rt_timespec_of(int64_t ns);

/** Sleep until the CLOCK_MONOTONIC time deadline_ns [ns].
 * @retval 0 reached  @retval -EINTR a signal came first */
int rt_sleep_until(int64_t deadline_ns);

#endif /* POSIX_RT_RT_SETUP_H */

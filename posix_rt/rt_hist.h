/*
 * rt_hist - a wake-up lateness (or any latency) histogram in 1 us bins, for the 1 kHz loops
 * of rig_ctrl and the plant node: no allocation, O(1) add, percentiles at exit.
 *
 * Bins 0..RT_HIST_MAX_US-1 hold one microsecond each; bin RT_HIST_MAX_US holds everything at
 * or above it (the overflow bin). max_us is the largest sample exactly (not capped), so a
 * percentile that falls into the overflow bin is reported as max_us.
 */
#ifndef POSIX_RT_RT_HIST_H
#define POSIX_RT_RT_HIST_H

#include <stdint.h>

#define RT_HIST_MAX_US 20000 /**< [us] last bin: 20 ms and more */

typedef struct {
    uint32_t bins[RT_HIST_MAX_US + 1]; /**< [samples] per 1 us bin; the last one is overflow */
    uint64_t n;                        /**< [samples] */
    int64_t max_us;                    /**< [us] largest sample (0 when empty) */
    double sum_us;                     /**< [us] sum of the samples, for the mean */
} rt_hist_t;

/** Add one sample [us]; negative samples count as 0 (a wake-up cannot be early). */
void rt_hist_add(rt_hist_t *h, int64_t us);

/** The p-quantile (0 < p <= 1) [us]: the smallest bin holding at least ceil(p n) samples;
 * max_us for the overflow bin; 0 when empty. */
int64_t rt_hist_pct(const rt_hist_t *h, double p);

/** Mean [us], 0 when empty. */
double rt_hist_mean(const rt_hist_t *h);

#endif /* POSIX_RT_RT_HIST_H */

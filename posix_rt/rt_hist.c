/* rt_hist - see rt_hist.h. */
#include "rt_hist.h"

#include <math.h>

void rt_hist_add(rt_hist_t *h, int64_t us)
{
    if (us < 0) {
        us = 0;
    }
    h->bins[us > RT_HIST_MAX_US ? RT_HIST_MAX_US : us]++;
    h->n++;
    h->sum_us += (double)us;
    if (us > h->max_us) {
        h->max_us = us;
    }
}

int64_t rt_hist_pct(const rt_hist_t *h, double p)
{
    if (h->n == 0) {
        return 0;
    }
    const uint64_t want = (uint64_t)ceil(p * (double)h->n);
    uint64_t acc = 0;
    for (int64_t i = 0; i <= RT_HIST_MAX_US; i++) {
        acc += h->bins[i];
        if (acc >= want && want > 0) {
            return i == RT_HIST_MAX_US ? h->max_us : i;
        }
    }
    return h->max_us;
}

double rt_hist_mean(const rt_hist_t *h)
{
    return h->n > 0 ? h->sum_us / (double)h->n : 0.0;
}

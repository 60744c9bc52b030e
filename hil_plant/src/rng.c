/* xoshiro256** + splitmix64 seeding + Box-Muller. */
#include "hil_plant/rng.h"
#include "hil_plant/plant.h"

#include <math.h>

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

void plant_rng_seed(uint64_t s[4], uint64_t seed)
{
    uint64_t x = seed;
    for (int i = 0; i < 4; i++) {
        s[i] = splitmix64(&x);
    }
}

static uint64_t rotl(uint64_t x, int k)
{
    return (x << k) | (x >> (64 - k));
}

uint64_t plant_rng_next(uint64_t s[4])
{
    const uint64_t result = rotl(s[1] * 5u, 7) * 9u;
    const uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
}

double plant_rng_uniform(uint64_t s[4])
{
    /* 53 random bits, offset by half a step: (k + 0.5) / 2^53 */
    return ((double)(plant_rng_next(s) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

double plant_rng_gauss(uint64_t s[4], bool *have, double *spare)
{
    if (*have) {
        *have = false;
        return *spare;
    }
    const double u1 = plant_rng_uniform(s);
    const double u2 = plant_rng_uniform(s);
    const double r = sqrt(-2.0 * log(u1));
    const double a = 2.0 * PLANT_PI * u2;
    *spare = r * sin(a);
    *have = true;
    return r * cos(a);
}

/*
 * hil_plant noise source: xoshiro256** (Blackman & Vigna) seeded through splitmix64, and
 * Box-Muller normal deviates. Same seed -> same bits on every platform with IEEE doubles.
 */
#ifndef HIL_PLANT_RNG_H
#define HIL_PLANT_RNG_H

#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Seed the 256-bit state s from a 64-bit seed (splitmix64). */
void plant_rng_seed(uint64_t s[4], uint64_t seed);

/* Next 64 random bits. */
uint64_t plant_rng_next(uint64_t s[4]);

/* Uniform in (0, 1): never 0, never 1. */
double plant_rng_uniform(uint64_t s[4]);

/* Standard normal deviate (Box-Muller, the spare is kept in *have / *spare). */
double plant_rng_gauss(uint64_t s[4], bool *have, double *spare);

#ifdef __cplusplus
}
#endif

#endif /* HIL_PLANT_RNG_H */

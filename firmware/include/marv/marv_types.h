/**
 * @file marv_types.h
 * @brief The one scalar type, shared constants and the error-code convention of the marv core.
 *
 * Conventions used by every module of the core (see docs/controller.md):
 *  - All state lives in structs the caller owns; no module has globals or uses the heap.
 *  - Time is passed in explicitly as `uint32_t` milliseconds (wrap-around safe differences).
 *  - Lengths in metres, angles in radians, angular rates in rad/s, unless a name says `_deg`.
 *  - Angles are wrapped to (-pi, pi].
 *  - Functions that can fail return `int`: 0 (MARV_OK) on success, a negative code otherwise.
 *    Each module owns a range of codes so that a code names the module and the parameter:
 *      chain -100..-199, path -200..-299, kinematic/dynamic/gains -300..-399,
 *      estimator -400..-499, supervisor -500..-599, controller -600..-699, protocol -700..-799,
 *      slcan (Lawicel ASCII codec, marv_slcan.h) -860..-879, best -880..-899, node -900..-949,
 *      mission -950..-999.
 *    (-800..-859 belong to the Cortex-M port's HALs: CAN -800..-819, UART -820..-839.)
 */
#ifndef MARV_TYPES_H
#define MARV_TYPES_H

#include <stdint.h>

/** The build's scalar: MARV_FIXED=1 selects the fixed-point core (Q16.16), 0 (the default) the
 *  float32 one. Both compile from the same sources: the core does all its arithmetic, its
 *  comparisons and its conversions on marv_real through marv_math.h (marv_add, marv_mul,
 *  marv_lt, marv_from_int, ...), never with C's operators. */
#ifndef MARV_FIXED
#define MARV_FIXED 0
#endif

#if MARV_FIXED
/** The one scalar type of the fixed-point core: Q16.16 (value * 65536 in an int32_t; range
 *  +-32767.99998, resolution 1.53e-5), wrapped in a struct so that C's arithmetic operators do
 *  not compile on it: every operation goes through marv_math.h, which saturates. Passed and
 *  returned in one register like the integer itself. */
typedef struct {
    int32_t q; /**< value * 65536 */
} marv_real;

/** The Q16.16 integer of a numeric literal, rounded to nearest (a constant expression). Keep
 *  literals within +-32767.99998: GCC folds one beyond the range to INT32_MAX/MIN without a
 *  warning (the core's out-of-range constants have their own fixed-point values). */
#define MARV_RQ(x) ((int32_t)(((x) * 65536.0) + (((x) >= 0.0) ? 0.5 : -0.5)))
/** Literal of the scalar type: MARV_R(0.5) is the Q16.16 value 32768. */
#define MARV_R(x) ((marv_real){MARV_RQ(x)})
/** The same as an initialiser of a static object (generated mission tables). */
#define MARV_RI(x) {MARV_RQ(x)}
#else
/** The one scalar type of the core: float32 (see MARV_FIXED). */
typedef float marv_real;

/** Literal of the scalar type: MARV_R(0.5) is 0.5f. */
/* cppcheck-suppress misra-c2012-20.10 ; pastes the f suffix onto the decimal literal argument: MARV_R(0.5) is the float constant 0.5f, no double constant converted at run time (-Wdouble-promotion) */
#define MARV_R(x) ((marv_real)(x##f))
/** The same as an initialiser of a static object (generated mission tables): 0.5f. */
/* cppcheck-suppress misra-c2012-20.10 ; as MARV_R: the f suffix pasted onto a decimal literal */
#define MARV_RI(x) x##f
#endif

/** Marks a function that runs once or seldom (initialisation, validation): GCC and Clang
 *  optimise it for size and lay out its calls as unlikely (the microcontroller's flash
 *  budget); nothing elsewhere. */
#if defined(__GNUC__)
#define MARV_COLD __attribute__((cold))
#else
#define MARV_COLD
#endif

#define MARV_PI MARV_R(3.14159265358979323846)
#define MARV_TWO_PI MARV_R(6.28318530717958647692)
#define MARV_HALF_PI MARV_R(1.57079632679489661923)
#define MARV_DEG2RAD MARV_R(0.01745329251994329577)
#define MARV_RAD2DEG MARV_R(57.2957795130823208768)

/** Compile-time maximum number of passive trailers (the paper uses 2). */
#ifndef MARV_MAX_TRAILERS
#define MARV_MAX_TRAILERS 4
#endif

/** Generic codes shared by all modules. */
#define MARV_OK 0
#define MARV_E_NULL (-1)    /**< a required pointer argument was NULL */
#define MARV_E_NONFINITE (-2) /**< an input was NaN or infinite */
#define MARV_E_RANGE (-3)   /**< an input was outside its documented range */

#endif /* MARV_TYPES_H */

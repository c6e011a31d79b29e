/**
 * @file marv_replay_data.h
 * @brief Layout of a recorded controller run, shared by the host recorder
 *        (tests/cross/record_main.c, which writes it as a C source of const tables) and the
 *        replay image (src/replay_main.c, which feeds the inputs to the core again and compares).
 *
 * Every float is written as a C99 hexadecimal literal, so the tables hold the host's values
 * bit for bit. The image is built with the data by configuring the cross build with
 * -DMARV_REPLAY_DATA=<file.c>; without it an empty table is linked (the image then reports
 * that it has nothing to compare and exits with MARV_REPLAY_EXIT_NO_DATA).
 */
#ifndef MARV_REPLAY_DATA_H
#define MARV_REPLAY_DATA_H

#include <stdint.h>

#include "marv/marv_types.h"

/** Float outputs recorded per step, in this order (names for reports in the same order). */
/* cppcheck-suppress misra-c2012-5.7 ; an untagged type: it has no tag name to clash; cppcheck's addon gives anonymous types generated names (Anonymous0, ...) that repeat from file to file */
/* cppcheck-suppress misra-c2012-2.4 ; an untagged enum declares no tag, so none is unused (its constants MARV_RP_* are); the addon reports the generated name it gives anonymous types */
enum {
    MARV_RP_U0_CMD = 0, /**< u0 command (after the dynamic compensator and saturation) */
    MARV_RP_W0_CMD,     /**< w0 command */
    MARV_RP_V_LEFT,     /**< left wheel speed set-point */
    MARV_RP_V_RIGHT,    /**< right wheel speed set-point */
    MARV_RP_K1,         /**< gains used in the step (eqs 26-28) */
    MARV_RP_KU,
    MARV_RP_KW,
    MARV_RP_U0_REF_K,   /**< kinematic reference handed to the tractor (eqs 8-11) */
    MARV_RP_W0_REF_K,
    MARV_RP_UN_REF,     /**< kinematic law at the last trailer (eqs 19-20) */
    MARV_RP_WN_REF,
    MARV_RP_XC,         /**< control point */
    MARV_RP_YC,
    MARV_RP_CROSS,      /**< signed cross-track error */
    MARV_RP_NF          /**< number of float channels */
};

/** Names of the float channels, MARV_RP_NF entries. */
#define MARV_RP_NAMES                                                                      \
    {"u0_cmd", "w0_cmd", "v_left", "v_right", "K1", "ku", "kw", "u0_ref_k", "w0_ref_k",   \
     "uN_ref", "wN_ref", "xc", "yc", "cross_track"}

/** Number of leading channels that are the controller's outputs proper (commands, wheel
 *  speeds, gains); the rest are intermediate values, compared and reported as well. */
#define MARV_RP_N_OUTPUTS 7

/** The controller's inputs of one step (ideal sensor: the exact plant state, rounded to float). */
typedef struct {
    uint32_t now_ms;
    float x0;                           /**< tractor pose */
    float y0;                           /**< tractor pose */
    float psi0;                         /**< tractor pose */
    float u0;                           /**< tractor velocities */
    float w0;                           /**< tractor velocities */
    float gamma[MARV_MAX_TRAILERS + 1]; /**< hitch angles [1..N] */
} marv_replay_input;

/** The controller's outputs of one step. */
typedef struct {
    int32_t rc;           /**< return code of marv_controller_step() */
    uint32_t mode;        /**< marv_mode */
    uint32_t faults;
    uint32_t flags;       /**< bit 0 enable, bit 1 saturated, bit 2 gains_active */
    float f[MARV_RP_NF];
} marv_replay_output;

/** Start of the run and bookkeeping. */
typedef struct {
    uint32_t n_steps;
    uint32_t max_trailers;              /**< MARV_MAX_TRAILERS of the recording build */
    uint32_t init_ms;                   /**< time of marv_controller_init() */
    float tractor_x;                         /**< start pose given to marv_controller_init() */
    float tractor_y;                         /**< start pose given to marv_controller_init() */
    float tractor_psi;                       /**< start pose given to marv_controller_init() */
    float gamma[MARV_MAX_TRAILERS + 1]; /**< start hitch angles */
    uint32_t host_sizeof_controller;    /**< sizeof(marv_controller) on the recording host */
} marv_replay_header;

extern const marv_replay_header marv_replay_hdr;
/* cppcheck-suppress misra-c2012-8.11 ; the length is the recording's: the replay data are generated per recording (replay_empty.c: one entry), marv_replay_hdr.n_steps gives it and bounds every index */
extern const marv_replay_input marv_replay_in[];
/* cppcheck-suppress misra-c2012-8.11 ; the length is the recording's: the replay data are generated per recording (replay_empty.c: one entry), marv_replay_hdr.n_steps gives it and bounds every index */
extern const marv_replay_output marv_replay_out[];

/** Exit status of the replay image (semihosting SYS_EXIT_EXTENDED -> qemu's exit status). */
#define MARV_REPLAY_EXIT_OK 0
#define MARV_REPLAY_EXIT_TOLERANCE 1 /**< a relative difference above the tolerance */
#define MARV_REPLAY_EXIT_DISCRETE 2  /**< mode, faults, flags or return code differ */
#define MARV_REPLAY_EXIT_NO_DATA 3   /**< built without -DMARV_REPLAY_DATA */
#define MARV_REPLAY_EXIT_INIT 4      /**< config/init failed, or the data does not fit the build */
#define MARV_REPLAY_EXIT_CAN 5       /**< the CAN HAL loopback check failed */
#define MARV_REPLAY_EXIT_FAULT 10    /**< HardFault or another unexpected exception */

#endif /* MARV_REPLAY_DATA_H */

/**
 * @file marv_fw.h
 * @brief The controller firmware marv_fw (src/fw_main.c): its compiled-in mission, exit codes,
 *        and the hooks of the scripted bus partner of the loopback build.
 *
 * The mission: `marv_fw_mission` is generated at build time by marv_mission_gen from the
 * mission (or scenario) file given to CMake as -DMARV_MISSION=FILE (default
 * scenarios/paper_a_perp.json; -DMARV_MISSION_CASE, -DMARV_MISSION_METHOD select a case and
 * override the method), into the build tree (mission_config.c). Nothing of the file is parsed
 * on the target.
 *
 * Two images: marv_fw.elf with the SLCAN back-end of the CAN HAL (src/can_slcan.c, over the
 * board's UART), and marv_fw_loopback.elf with the emulator (src/can_emu.c, whose every sent
 * frame comes back) plus a scripted drive and hitch encoder (src/fw_partner.c: WHEEL_ODOM and
 * HITCH every 20 ms from a drive that follows the node's own WHEEL_CMD through the paper's
 * robot dynamics, eq. 12, and the trailers' kinematics). The loopback image runs without any
 * host: the deterministic step cost under qemu -icount, and a check that the node runs its
 * mission to the end without a fault.
 *
 * Semihosting (the figures, the exit status) is on by default: these images are for qemu and
 * debug probes. -DMARV_FW_SEMIHOSTING=OFF builds marv_fw for a board without a debugger
 * (BKPT would fault there): no output, and at the end of the mission the node stays on the
 * bus (STOPPED heartbeats) instead of exiting.
 */
#ifndef MARV_FW_H
#define MARV_FW_H

#include <stdint.h>

#include "marv/marv_mission.h"
#include "marv/marv_protocol.h"

/** The mission (generated). */
extern const marv_mission_params marv_fw_mission;

/** Exit status of the image (semihosting) under qemu. */
#define MARV_FW_EXIT_OK 0      /**< the mission ended (after its duration + 1 s) */
#define MARV_FW_EXIT_FAULT 2   /**< loopback build: the node ended with a controller fault */
#define MARV_FW_EXIT_MISSION 3 /**< the mission was rejected by the controller */
#define MARV_FW_EXIT_BUS 4     /**< the CAN HAL did not start */

/** Scripted bus partner (loopback build; empty functions in the SLCAN build). */
void marv_fw_partner_init(const marv_mission_params *m, uint64_t now_us);
/** Injects the sensor frames due at now_us into the emulator's receive queue. */
void marv_fw_partner_poll(uint64_t now_us);
/** A frame the node sent (the partner's drive follows WHEEL_CMD). */
void marv_fw_partner_on_tx(const marv_can_frame *f);
/** 1 when the partner has frames due before the next SysTick (do not sleep). */
int marv_fw_partner_pending(void);
/** 1 in the loopback build. */
int marv_fw_partner_active(void);
/** Frames the partner put into the emulator's queue, and those the full queue refused. */
void marv_fw_partner_stats(uint32_t *injected, uint32_t *refused);

#endif /* MARV_FW_H */

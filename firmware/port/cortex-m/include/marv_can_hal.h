/**
 * @file marv_can_hal.h
 * @brief The CAN interface the firmware talks to: init, send, receive with a timeout.
 *
 * One bus per port (the robot has one). Classic CAN 2.0A/B frames (8 data bytes at most); CAN FD
 * is not used. The functions never allocate and never block longer than the timeout given.
 * The controller core does not use this header: the application moves frames between the bus
 * and the core's inputs/outputs (the core itself is pure computation).
 *
 * Implementations
 *  - src/can_emu.c (this repository): emulator/loopback for qemu and host tests. Every frame
 *    sent is queued to the receive side (ring buffer of MARV_CAN_EMU_DEPTH frames) as if
 *    another node had echoed it; marv_can_emu_inject() queues a frame "from the bus".
 *    Acceptance filtering and the timeout behave as on hardware.
 *
 *  - src/can_slcan.c (this repository): SLCAN (Lawicel ASCII) over the board's UART
 *    (marv_uart.h): the microcontroller is the SLCAN device on its serial line, as a USB-CAN
 *    adapter is; the host opens the channel (C, Sn, O) and exchanges frame lines with it (the
 *    core's marv_slcan module: the same dialect as the Linux port). For boards without a CAN
 *    controller (over a USB-serial link), and for processor-in-the-loop runs under qemu. Sends
 *    before the host opened the channel give MARV_CAN_E_CLOSED.
 *
 *  - bxCAN (STM32F1/F2/F4/F7/L4, "basic extended CAN"): init leaves sleep (MCR.SLEEP = 0),
 *    requests initialisation mode (MCR.INRQ = 1, wait MSR.INAK), programs CAN_BTR from the APB1
 *    clock (bit rate = f_APB1 / (BRP + 1) / (1 + TS1 + TS2); e.g. 42 MHz, 500 kbit/s:
 *    prescaler 6, TS1 = 11 tq, TS2 = 2 tq, SJW = 1 tq, sample point 12/14 = 85.7 %; the
 *    register fields hold value - 1), sets MCR.ABOM (automatic bus-off recovery) and TXFP (FIFO
 *    order), loads one 32-bit mask filter bank from `filter_id`/`filter_mask` (CAN_FMR.FINIT,
 *    FS1R, FM1R = mask mode, FA1R) into FIFO 0, then leaves init mode (INRQ = 0, wait INAK = 0).
 *    send: a free transmit mailbox (TSR.TME0..2), TIxR/TDTxR/TDLxR/TDHxR, set TIxR.TXRQ; no
 *    free mailbox -> MARV_CAN_E_BUSY. receive: RF0R.FMP0 != 0 -> read RI0R/RDT0R/RDL0R/RDH0R,
 *    release with RF0R.RFOM0; usually the FIFO 0 interrupt (CAN_IT_FMP0) copies frames into a
 *    ring buffer like the emulator's and receive() waits on it. RF0R.FOVR0 -> `overruns`.
 *    Bus-off/error passive from ESR -> MARV_CAN_E_BUS_OFF.
 *
 *  - FDCAN (STM32G4/H7/U5, Bosch M_CAN) in classic mode: CCCR.INIT + CCE, CCCR.FDOE = 0,
 *    nominal bit timing NBTP (NBRP, NTSEG1, NTSEG2, NSJW, each value - 1; e.g. 80 MHz kernel
 *    clock, 500 kbit/s: prescaler 10, 1 + 13 + 2 = 16 tq, sample point 87.5 %), one standard
 *    (or extended) filter element in message RAM "classic filter: id + mask -> Rx FIFO 0",
 *    global filter RXGFC rejecting non-matching frames, TX FIFO mode; leave INIT.
 *    send: TXFQS.TFQF (queue full) -> MARV_CAN_E_BUSY, else write the Tx buffer element at
 *    TXFQS.TFQPI and set TXBAR. receive: RXF0S.F0FL > 0 -> read the element at F0GI, then
 *    acknowledge with RXF0A; RXF0S.RF0L (message lost) -> `overruns`. PSR.BO -> BUS_OFF.
 *
 *  - MCP2515 over SPI (stand-alone controller, e.g. with a 16 MHz crystal): SPI mode 0,0 up to
 *    10 MHz; RESET (0xC0), then in configuration mode CNF1..CNF3 (bit time = 2 (BRP+1)/f_osc
 *    per tq; 16 MHz, 500 kbit/s: BRP = 0 -> tq = 125 ns, 16 tq = sync 1 + PRSEG 5 + PHSEG1 8 +
 *    PHSEG2 2, sample point 87.5 %: CNF1 = 0x00, CNF2 = 0xBC (BTLMODE | PHSEG1-1 = 7 << 3 |
 *    PRSEG-1 = 4), CNF3 = 0x01 (PHSEG2-1)), RXM0/RXF0 from `filter_mask`/`filter_id`, CANINTE
 *    RX0IE/RX1IE, CANCTRL to normal mode (REQOP = 000, or 010 for loopback). send: LOAD TX
 *    BUFFER (0x40 + n) then RTS (0x80 | 1 << n) on a buffer whose TXREQ is clear (READ STATUS
 *    0xA0), none free -> MARV_CAN_E_BUSY. receive: the INT pin (EXTI) or READ STATUS polling;
 *    READ RX BUFFER (0x90/0x94) also clears RXnIF. EFLG.RX0OVR/RX1OVR -> `overruns`,
 *    EFLG.TXBO -> BUS_OFF. SPI transfers take tens of microseconds: do not call from the
 *    control step's critical path more than needed.
 *
 * Error codes (-800..-819, the port's range; the core uses -1..-799).
 */
#ifndef MARV_CAN_HAL_H
#define MARV_CAN_HAL_H

#include <stdint.h>

#define MARV_CAN_OK 0
#define MARV_CAN_E_NULL (-801)      /**< a required pointer was NULL */
#define MARV_CAN_E_PARAM (-802)     /**< invalid configuration or frame (dlc > 8, id too wide) */
#define MARV_CAN_E_NOT_INIT (-803)  /**< send/receive before a successful marv_can_init() */
#define MARV_CAN_E_BUSY (-804)      /**< no free transmit mailbox/queue entry: retry later */
#define MARV_CAN_E_TIMEOUT (-805)   /**< no frame arrived within the timeout */
#define MARV_CAN_E_BUS_OFF (-806)   /**< the controller is bus-off (too many errors) */
#define MARV_CAN_E_HW (-807)        /**< the controller did not respond (init/mode change) */
#define MARV_CAN_E_CLOSED (-808)    /**< SLCAN: the host has not opened the channel (yet) */

#define MARV_CAN_STD_ID_MAX 0x7FFu      /**< 11-bit identifier */
#define MARV_CAN_EXT_ID_MAX 0x1FFFFFFFu /**< 29-bit identifier */

/** One classic CAN frame. */
typedef struct {
    uint32_t id;       /**< identifier, 11 bit (extended = 0) or 29 bit (extended = 1) */
    uint8_t extended;  /**< 1: 29-bit identifier */
    uint8_t rtr;       /**< 1: remote frame (no data) */
    uint8_t dlc;       /**< data length 0..8 */
    uint8_t data[8];   /**< payload; bytes beyond dlc are don't-care */
} marv_can_hal_frame;

/** Bus set-up. */
typedef struct {
    uint32_t bitrate;     /**< bit/s: 125000, 250000, 500000 or 1000000 */
    uint32_t filter_id;   /**< acceptance: a frame passes when (id & filter_mask) == */
    uint32_t filter_mask; /**<   (filter_id & filter_mask); mask 0 accepts every frame */
    uint8_t loopback;     /**< 1: internal loopback (bxCAN BTR.LBKM, FDCAN TEST.LBCK,
                               MCP2515 REQOP loopback); the emulator always loops back */
} marv_can_config;

/** Counters since init. */
typedef struct {
    uint32_t tx_frames;
    uint32_t rx_frames;   /**< frames accepted by the filter and queued */
    uint32_t rx_filtered; /**< frames rejected by the filter */
    uint32_t overruns;    /**< frames lost because the receive queue was full */
    uint32_t tx_busy;     /**< sends refused with MARV_CAN_E_BUSY */
} marv_can_stats;

/**
 * Configure the controller and join the bus. May be called again to reconfigure (queues are
 * flushed, counters reset).
 * @return MARV_CAN_OK, MARV_CAN_E_NULL, MARV_CAN_E_PARAM (unsupported bit rate), MARV_CAN_E_HW.
 */
int marv_can_init(const marv_can_config *cfg);

/**
 * Queue one frame for transmission; does not wait for the bus.
 * @return MARV_CAN_OK, MARV_CAN_E_NULL, MARV_CAN_E_PARAM (dlc > 8 or id out of range),
 *         MARV_CAN_E_NOT_INIT, MARV_CAN_E_BUSY (all mailboxes full), MARV_CAN_E_BUS_OFF.
 */
int marv_can_send(const marv_can_hal_frame *frame);

/**
 * Take the oldest received frame, waiting at most `timeout_ms` milliseconds for one
 * (0 = poll: return at once). The wait sleeps (WFI) between interrupts.
 * @return MARV_CAN_OK (frame filled), MARV_CAN_E_NULL, MARV_CAN_E_NOT_INIT,
 *         MARV_CAN_E_TIMEOUT (frame untouched), MARV_CAN_E_BUS_OFF.
 */
int marv_can_receive(marv_can_hal_frame *frame, uint32_t timeout_ms);

/** Copy the counters (NULL is ignored). */
void marv_can_get_stats(marv_can_stats *stats);

/** Received data not taken by marv_can_receive() yet (frames, or bytes of frame lines), 0 when
 *  there is none: the application may sleep. */
uint32_t marv_can_rx_pending(void);

/** Bytes or frames accepted by marv_can_send() that have not left yet (0: all sent). */
uint32_t marv_can_tx_pending(void);

/** 1 when frames can flow (a CAN controller joined the bus; SLCAN: the host opened the
 *  channel), 0 otherwise. */
int marv_can_link_open(void);

/** Emulator only (src/can_emu.c): depth of the receive ring buffer. */
#define MARV_CAN_EMU_DEPTH 16u

/** Emulator only: put a frame on the receive side as if another node had sent it (the
 *  acceptance filter applies). Same return codes as marv_can_send(), E_BUSY when full. */
int marv_can_emu_inject(const marv_can_hal_frame *frame);

#endif /* MARV_CAN_HAL_H */

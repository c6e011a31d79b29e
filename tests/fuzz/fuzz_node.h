/* The input format of fuzz_node (shared by the harness and the corpus generator).
 *
 *   byte 0      configuration flags (FN_CFG_*)
 *   byte 1      max_steps (0 = never end by step count)
 *   then records of FN_REC bytes, one received frame each:
 *     0..1      identifier, little-endian, bits 0-10; bits 11-14 (k) and 15: with bit 15 set
 *               the frame's receive stamp is k * 5 ms before the bus clock (a frame that waited
 *               in a queue; never before the node's start), else it is the bus clock
 *     2         control: bits 0-3 DLC (9..15 taken as 8), FN_CTL_* flags in bits 4-7
 *     3..10     the 8 data bytes
 *     11..12    time since the previous record, little-endian: bits 14-15 the unit
 *               (0: 1 us, 1: 100 us, 2: 10 ms, 3: 1 s), bits 0-13 the count
 * A trailing partial record is ignored. */
#ifndef MARV_FUZZ_NODE_H
#define MARV_FUZZ_NODE_H

#define FN_HEADER 2u
#define FN_REC 13u

#define FN_CFG_FREE_RUNNING 0x01u /* sync_window_us = 0 */
#define FN_CFG_RX_STAMPS 0x02u    /* rx_sample_times = 1 */
#define FN_CFG_LAW_BEST 0x04u     /* law BEST instead of the paper's */
#define FN_CFG_SAT_OFF 0x08u      /* saturation OFF (the drive clamps) */
#define FN_CFG_PERIOD_50 0x10u    /* 50-ms control period (marv_node_fit_sync) */
#define FN_CFG_STOP_FRAMES 0x20u  /* 8 stop frames instead of 3 */
#define FN_CFG_LATE_ORIGIN 0x40u  /* the node's clock starts at 10^12 us instead of 0 */
#define FN_CFG_NO_DYNAMIC 0x80u   /* dynamic compensator off */

#define FN_CTL_DLC_MASK 0x0Fu
#define FN_CTL_FIX_CRC 0x10u  /* the harness writes the right CRC into data[7] */
#define FN_CTL_BURST 0x20u    /* no poll right after this frame (more of the burst follows) */
#define FN_CTL_SMALL_OUT 0x40u /* polls until the next record hand out one frame at a time */
#define FN_CTL_SHUTDOWN 0x80u /* marv_node_shutdown() after this frame */

#define FN_DT_US(v) (0x0000u | (v))     /* v < 16384 */
#define FN_DT_100US(v) (0x4000u | (v))
#define FN_DT_10MS(v) (0x8000u | (v))
#define FN_DT_S(v) (0xC000u | (v))

#endif /* MARV_FUZZ_NODE_H */

/* LCM channel names of the marv message types (the .lcm files here). One place for C programs;
 * the Python tools have the same table in tools/marvtools/lcmtypes.py. */
#ifndef MARV_CHANNELS_H
#define MARV_CHANNELS_H

#define MARV_CHANNEL_STATE       "MARV_STATE"       /* marv_state_t */
#define MARV_CHANNEL_WHEEL_CMD   "MARV_WHEEL_CMD"   /* marv_wheel_cmd_t */
#define MARV_CHANNEL_CTRL_STATUS "MARV_CTRL_STATUS" /* marv_ctrl_status_t */
#define MARV_CHANNEL_RUN_INFO    "MARV_RUN_INFO"    /* marv_run_info_t */
#define MARV_CHANNEL_CAN         "MARV_CAN"         /* marv_can_frame_t */

#endif /* MARV_CHANNELS_H */

/* Linked when the build has no recorded run (MARV_REPLAY_DATA empty): zero steps. */
#include "marv_replay_data.h"

const marv_replay_header marv_replay_hdr = {0u, MARV_MAX_TRAILERS, 0u, 0.0f, 0.0f, 0.0f,
                                            {0.0f, 0.0f, 0.0f, 0.0f, 0.0f}, 0u};
const marv_replay_input marv_replay_in[1] = {{0u, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f,
                                              {0.0f, 0.0f, 0.0f, 0.0f, 0.0f}}};
const marv_replay_output marv_replay_out[1] = {{0, 0u, 0u, 0u, {0}}};

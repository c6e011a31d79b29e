/* Error texts of the simulator library. */
#include "marv_sim/plant.h"
#include "marv_sim/sensors.h"

const char *marv_sim_strerror(int code)
{
    switch (code) {
    case MARV_SIM_OK: return "ok";
    case MARV_SIM_E_NULL: return "NULL pointer argument";
    case MARV_SIM_E_N_TRAILERS: return "n_trailers outside 1..MARV_SIM_MAX_TRAILERS";
    case MARV_SIM_E_THETA: return "theta non-finite or theta1/theta2 <= 0";
    case MARV_SIM_E_L: return "trailer length L[i] non-finite or <= 0";
    case MARV_SIM_E_LH: return "hitch offset Lh[i] non-finite or < 0";
    case MARV_SIM_E_B: return "control point distance b non-finite or < 0";
    case MARV_SIM_E_TRACK: return "wheel track non-finite or <= 0";
    case MARV_SIM_E_WHEEL_RADIUS: return "wheel radius non-finite or <= 0";
    case MARV_SIM_E_U_LIMIT: return "u limit non-finite or <= 0";
    case MARV_SIM_E_W_LIMIT: return "w limit non-finite or <= 0";
    case MARV_SIM_E_RK4_DT: return "rk4_dt non-finite or outside (0, 0.1] s";
    case MARV_SIM_E_JACKKNIFE: return "jackknife threshold non-finite or outside (0, pi]";
    case MARV_SIM_E_NONFINITE: return "non-finite state or command";
    case MARV_SIM_E_DT: return "step dt non-finite, <= 0 or too many sub-steps";
    case MARV_SIM_E_DIVERGED: return "integrated state became non-finite";
    case MARV_SIM_E_NOT_INIT: return "plant not initialised";
    case MARV_SIM_E_SENSOR_MODE: return "sensor mode invalid";
    case MARV_SIM_E_WHEEL_TICKS: return "wheel ticks per revolution must be >= 1";
    case MARV_SIM_E_HITCH_RES: return "hitch counts per revolution must be >= 2";
    case MARV_SIM_E_HITCH_OFFSET: return "hitch offset non-finite";
    case MARV_SIM_E_HITCH_NOISE: return "hitch noise std non-finite or < 0";
    case MARV_SIM_E_SENSOR_N: return "sensor n_trailers outside 1..MARV_SIM_MAX_TRAILERS";
    case MARV_SIM_E_HITCH_SIGN: return "hitch sign neither +1 nor -1";
    default: return "unknown error code";
    }
}


/* LCM log writer for batch runs. See marv_sim/lcmlog.h. */
#include "marv_sim/lcmlog.h"

#include "marv/marv_math.h"

#include <lcm/eventlog.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "marv_channels.h"
#include "marv_ctrl_status_t.h"
#include "marv_run_info_t.h"
#include "marv_state_t.h"
#include "marv_wheel_cmd_t.h"

struct marv_sim_lcmlog {
    lcm_eventlog_t *log;
    long events;
    unsigned errors;
    int16_t counter;
    double u_drive, w_drive;
    char method[32];
    char name[MARV_SIM_SCENARIO_NAME_MAX];
    unsigned char buf[4096];
};

static int64_t usec(double t_s) { return (int64_t)(t_s * 1e6 + 0.5); }

static void write_event(marv_sim_lcmlog *l, const char *channel, int64_t utime, int len)
{
    lcm_eventlog_event_t ev;
    if (len < 0) {
        l->errors++;
        return;
    }
    memset(&ev, 0, sizeof(ev));
    ev.eventnum = l->events;
    ev.timestamp = utime;
    ev.channellen = (int32_t)strlen(channel);
    ev.channel = (char *)channel;
    ev.datalen = len;
    ev.data = l->buf;
    if (lcm_eventlog_write_event(l->log, &ev) != 0) {
        l->errors++;
        return;
    }
    l->events++;
}

marv_sim_lcmlog *marv_sim_lcmlog_open(const char *path, char *err, size_t errlen)
{
    marv_sim_lcmlog *l = calloc(1, sizeof(*l));
    if (l == NULL) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    l->log = lcm_eventlog_create(path, "w");
    if (l->log == NULL) {
        snprintf(err, errlen, "cannot write the log %s", path);
        free(l);
        return NULL;
    }
    return l;
}

static void on_start(void *ctx, const marv_sim_scenario *sc)
{
    marv_sim_lcmlog *l = ctx;
    marv_run_info_t ri;
    char *json = marv_sim_scenario_to_json(sc);
    const marv_mission_method_info *mi = marv_mission_method_info_get(sc->mission.method);
    int len;
    snprintf(l->name, sizeof(l->name), "%s", sc->mission.name);
    snprintf(l->method, sizeof(l->method), "%s", mi != NULL ? mi->name : "unknown");
    ri.utime = 0;
    ri.scenario_name = l->name;
    ri.method = l->method;
    ri.scenario_json = json != NULL ? json : (char *)"{}";
    ri.source = (char *)"batch";
    len = marv_run_info_t_encode(l->buf, 0, (int)sizeof(l->buf), &ri);
    write_event(l, MARV_CHANNEL_RUN_INFO, 0, len);
    free(json);
}

static void on_state(void *ctx, const marv_sim_plant_output *o)
{
    marv_sim_lcmlog *l = ctx;
    marv_state_t s;
    double x[MARV_SIM_MAX_ELEMENTS], y[MARV_SIM_MAX_ELEMENTS], psi[MARV_SIM_MAX_ELEMENTS];
    double g[MARV_SIM_MAX_ELEMENTS];
    int i, len;
    for (i = 0; i <= o->n_trailers; ++i) {
        x[i] = o->x[i];
        y[i] = o->y[i];
        psi[i] = o->psi[i];
    }
    for (i = 1; i <= o->n_trailers; ++i) {
        g[i - 1] = o->gamma[i];
    }
    s.utime = usec(o->t);
    s.t_s = o->t;
    s.n_trailers = (int8_t)o->n_trailers;
    s.n_elements = (int8_t)(o->n_trailers + 1);
    s.x = x;
    s.y = y;
    s.psi = psi;
    s.gamma = g;
    s.u0 = o->u[0];
    s.w0 = o->w[0];
    s.wheel_left_mps = o->wheel_left;
    s.wheel_right_mps = o->wheel_right;
    s.xc = o->xc;
    s.yc = o->yc;
    s.jackknife = o->jackknife_now ? 1 : 0;
    s.u_drive_mps = l->u_drive;
    s.w_drive_rps = l->w_drive;
    len = marv_state_t_encode(l->buf, 0, (int)sizeof(l->buf), &s);
    write_event(l, MARV_CHANNEL_STATE, s.utime, len);
}

static void on_control(void *ctx, const marv_sim_step_info *si)
{
    marv_sim_lcmlog *l = ctx;
    const marv_controller_outputs *c = si->ctrl;
    marv_wheel_cmd_t w;
    marv_ctrl_status_t st;
    int len;
    const int64_t ut = usec(si->t_s);
    l->u_drive = si->u_drive;
    l->w_drive = si->w_drive;
    w.utime = ut;
    w.t_s = si->t_s;
    w.left_mps = marv_to_double(c->v_left_mps);
    w.right_mps = marv_to_double(c->v_right_mps);
    w.enable = c->enable ? 1 : 0;
    w.counter = l->counter;
    l->counter = (int16_t)((l->counter + 1) & 0x0F);
    len = marv_wheel_cmd_t_encode(l->buf, 0, (int)sizeof(l->buf), &w);
    write_event(l, MARV_CHANNEL_WHEEL_CMD, ut, len);

    st.utime = ut;
    st.t_s = si->t_s;
    st.mode = (int8_t)c->mode;
    st.fault = (int16_t)(c->faults & 0x7FFF);
    st.K1 = marv_to_double(c->gains.K1);
    st.K2 = marv_to_double(c->gains.K2);
    st.ku = marv_to_double(c->gains.ku);
    st.kw = marv_to_double(c->gains.kw);
    st.cross_track_m = marv_to_double(c->cross_track_m);
    st.u0ref = marv_to_double(c->u0_cmd);
    st.w0ref = marv_to_double(c->w0_cmd);
    st.path_param = marv_to_double(c->path_t);
    st.xd = marv_to_double(c->xd);
    st.yd = marv_to_double(c->yd);
    len = marv_ctrl_status_t_encode(l->buf, 0, (int)sizeof(l->buf), &st);
    write_event(l, MARV_CHANNEL_CTRL_STATUS, ut, len);
}

void marv_sim_lcmlog_observer(marv_sim_lcmlog *log, marv_sim_observer *obs)
{
    memset(obs, 0, sizeof(*obs));
    obs->ctx = log;
    obs->on_start = on_start;
    obs->on_state = on_state;
    obs->on_control = on_control;
    obs->state_period_s = 0.02;
}

unsigned marv_sim_lcmlog_errors(const marv_sim_lcmlog *log) { return log != NULL ? log->errors : 1u; }

long marv_sim_lcmlog_close(marv_sim_lcmlog *log)
{
    long n;
    if (log == NULL) {
        return -1;
    }
    lcm_eventlog_destroy(log->log);
    n = log->errors ? -1 : log->events;
    free(log);
    return n;
}

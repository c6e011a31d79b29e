/* Build-time check of the generated C bindings: encode/decode round trips with hand-computed
 * sizes, and a publish/subscribe over in-process memq:// (no network). Exit 0 ok, 1 failure. */
#include <stdio.h>
#include <string.h>

#include <lcm/lcm.h>

#include "marv_can_frame_t.h"
#include "marv_channels.h"
#include "marv_run_info_t.h"
#include "marv_state_t.h"

static int failures = 0;

#define CHECK(cond)                                                          \
    do {                                                                     \
        if (!(cond)) {                                                       \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, \
                    #cond);                                                  \
            failures++;                                                      \
        }                                                                    \
    } while (0)

static void fill_state(marv_state_t *s, double *x, double *y, double *psi, double *gamma)
{
    memset(s, 0, sizeof *s);
    s->utime = 1234567;
    s->t_s = 1.25;
    s->n_trailers = 2;
    s->n_elements = 3;
    x[0] = 1.0; x[1] = 0.5; x[2] = -0.25;
    y[0] = -2.0; y[1] = -2.5; y[2] = -3.0;
    psi[0] = 0.1; psi[1] = 0.2; psi[2] = 0.4;
    gamma[0] = -0.1; gamma[1] = -0.2;
    s->x = x;
    s->y = y;
    s->psi = psi;
    s->gamma = gamma;
    s->u0 = -0.35;
    s->w0 = 0.05;
    s->wheel_left_mps = -0.3;
    s->wheel_right_mps = -0.4;
    s->xc = -0.6;
    s->yc = -3.1;
    s->jackknife = 1;
    s->u_drive_mps = -0.35;
    s->w_drive_rps = 0.05;
}

static void check_state_roundtrip(void)
{
    double x[3], y[3], psi[3], gamma[2];
    marv_state_t s, d;
    unsigned char buf[512];
    int n, m, i;

    fill_state(&s, x, y, psi, gamma);
    /* 8 fingerprint + 8 utime + 8 t_s + 1 + 1 + 3 arrays * 3 * 8 + 2 * 8 + 6 * 8 + 1 boolean
     * + 2 * 8 (drive) */
    CHECK(marv_state_t_encoded_size(&s) == 179);
    n = marv_state_t_encode(buf, 0, (int)sizeof buf, &s);
    CHECK(n == 179);
    m = marv_state_t_decode(buf, 0, n, &d);
    CHECK(m == n);
    if (m != n) return;
    CHECK(d.utime == 1234567 && d.t_s == 1.25);
    CHECK(d.n_trailers == 2 && d.n_elements == 3);
    for (i = 0; i < 3; i++) CHECK(d.x[i] == x[i] && d.y[i] == y[i] && d.psi[i] == psi[i]);
    for (i = 0; i < 2; i++) CHECK(d.gamma[i] == gamma[i]);
    CHECK(d.u0 == -0.35 && d.w0 == 0.05 && d.xc == -0.6 && d.yc == -3.1);
    CHECK(d.wheel_left_mps == -0.3 && d.wheel_right_mps == -0.4 && d.jackknife == 1);
    CHECK(d.u_drive_mps == -0.35 && d.w_drive_rps == 0.05);
    marv_state_t_decode_cleanup(&d);

    /* A truncated buffer must be rejected, not read past. Note: lcm-gen's C decoder does not
     * free the arrays it allocated before it fails; one byte short fails at the last field,
     * after every array was allocated, so decode_cleanup frees them all here. */
    memset(&d, 0, sizeof d);
    CHECK(marv_state_t_decode(buf, 0, n - 1, &d) < 0);
    marv_state_t_decode_cleanup(&d);
}

static void check_run_info_and_can(void)
{
    marv_run_info_t r, rd;
    marv_can_frame_t c, cd;
    unsigned char buf[256];
    int n, i;
    char name[] = "paper_a", method[] = "paper", json[] = "{}", source[] = "batch";

    r.utime = 7;
    r.scenario_name = name;
    r.method = method;
    r.scenario_json = json;
    r.source = source;
    /* 8 fingerprint + 8 utime + each string: 4-byte length + bytes + NUL */
    CHECK(marv_run_info_t_encoded_size(&r) == 8 + 8 + (4 + 8) + (4 + 6) + (4 + 3) + (4 + 6));
    n = marv_run_info_t_encode(buf, 0, (int)sizeof buf, &r);
    CHECK(n > 0 && marv_run_info_t_decode(buf, 0, n, &rd) == n);
    if (n > 0) {
        CHECK(strcmp(rd.scenario_name, "paper_a") == 0 && strcmp(rd.source, "batch") == 0);
        marv_run_info_t_decode_cleanup(&rd);
    }

    memset(&c, 0, sizeof c);
    c.utime = 99;
    c.id = 0x123;
    c.len = 8;
    for (i = 0; i < 8; i++) c.data[i] = (uint8_t)(0xA0 + i);
    c.rx = 1;
    CHECK(marv_can_frame_t_encoded_size(&c) == 8 + 8 + 4 + 1 + 8 + 1);
    n = marv_can_frame_t_encode(buf, 0, (int)sizeof buf, &c);
    CHECK(n == 30 && marv_can_frame_t_decode(buf, 0, n, &cd) == n);
    CHECK(cd.id == 0x123 && cd.len == 8 && cd.data[7] == 0xA7 && cd.rx == 1);
    marv_can_frame_t_decode_cleanup(&cd);
}

static int received = 0;

static void on_state(const lcm_recv_buf_t *rbuf, const char *channel, const marv_state_t *msg,
                     void *user)
{
    (void)rbuf;
    (void)user;
    if (strcmp(channel, MARV_CHANNEL_STATE) == 0 && msg->n_elements == 3 && msg->x[2] == -0.25)
        received++;
}

static void check_pubsub(void)
{
    double x[3], y[3], psi[3], gamma[2];
    marv_state_t s;
    lcm_t *lcm = lcm_create("memq://");
    marv_state_t_subscription_t *sub;

    CHECK(lcm != NULL);
    if (lcm == NULL) return;
    sub = marv_state_t_subscribe(lcm, MARV_CHANNEL_STATE, on_state, NULL);
    fill_state(&s, x, y, psi, gamma);
    CHECK(marv_state_t_publish(lcm, MARV_CHANNEL_STATE, &s) == 0);
    CHECK(lcm_handle_timeout(lcm, 1000) > 0);
    CHECK(received == 1);
    marv_state_t_unsubscribe(lcm, sub);
    lcm_destroy(lcm);
}

int main(void)
{
    check_state_roundtrip();
    check_run_info_and_can();
    check_pubsub();
    if (failures) {
        fprintf(stderr, "%d check(s) failed\n", failures);
        return 1;
    }
    printf("LCM C bindings ok (state_t fingerprint 0x%016llx)\n",
           (unsigned long long)__marv_state_t_get_hash());
    return 0;
}

/* Unit tests of the simulator's fault injection (marv_sim/faults.h): the spec parser and its
 * messages, the canonical text, the plant-side faults, and the faulty bus link against the
 * protocol's own checker (what a receiver makes of lost, late, duplicated, corrupted and
 * reordered frames). */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "marv/marv_protocol.h"
#include "marv_sim/faults.h"
#include "marv_sim/scenario.h"

static char g_err[512];

static marv_sim_fault_set one(const char *spec)
{
    marv_sim_fault_set s;
    marv_sim_faults_default(&s);
    ck_assert_msg(marv_sim_faults_add(&s, spec, g_err, sizeof(g_err)) == 0, "%s: %s", spec, g_err);
    ck_assert_int_eq(s.n, 1);
    return s;
}

static void bad(const char *spec, const char *words)
{
    marv_sim_fault_set s;
    marv_sim_faults_default(&s);
    g_err[0] = '\0';
    ck_assert_int_eq(marv_sim_faults_add(&s, spec, g_err, sizeof(g_err)), MARV_SIM_FAULTS_E_SPEC);
    ck_assert_int_eq(s.n, 0);
    ck_assert_msg(strstr(g_err, words) != NULL, "'%s' -> '%s' (wanted '%s')", spec, g_err, words);
    ck_assert_msg(strncmp(g_err, "fault '", 7) == 0, "%s", g_err);
}

START_TEST(test_parse_every_kind)
{
    marv_sim_fault_set s;
    s = one("loss:dir=sensor,p=0.1");
    ck_assert_int_eq(s.f[0].kind, MARV_SIM_FK_LOSS);
    ck_assert_uint_eq(s.f[0].dirs, MARV_SIM_DIR_SENSOR);
    ck_assert_double_eq(s.f[0].p, 0.1);
    ck_assert(s.f[0].from_s == 0.0 && s.f[0].until_s == HUGE_VAL);
    s = one("burst:dir=cmd,every=1000,len=100,phase=20,from=2,until=8");
    ck_assert_uint_eq(s.f[0].dirs, MARV_SIM_DIR_CMD);
    ck_assert(s.f[0].every_ms == 1000.0 && s.f[0].len_ms == 100.0 && s.f[0].phase_ms == 20.0);
    ck_assert(s.f[0].from_s == 2.0 && s.f[0].until_s == 8.0);
    s = one("delay:dir=both,ms=30,jitter=10");
    ck_assert_uint_eq(s.f[0].dirs, MARV_SIM_DIR_SENSOR | MARV_SIM_DIR_CMD);
    ck_assert(s.f[0].ms == 30.0 && s.f[0].jitter_ms == 10.0);
    s = one("corrupt:dir=sensor,p=1,bits=3");
    ck_assert_int_eq(s.f[0].bits, 3);
    s = one("corrupt:dir=sensor,p=1");
    ck_assert_int_eq(s.f[0].bits, 1);
    s = one("silent:frames=odom,from=5");
    ck_assert_uint_eq(s.f[0].frames, MARV_SIM_SILENT_ODOM);
    s = one("stop:at=4.5");
    ck_assert_double_eq(s.f[0].from_s, 4.5);
    s = one("hitch:mode=stuck,hitch=2,from=3");
    ck_assert(s.f[0].mode == MARV_SIM_HITCH_STUCK && s.f[0].hitch == 2);
    s = one("hitch:mode=spike,counts=-200,p=0.05");
    ck_assert(s.f[0].value == -200.0 && s.f[0].p == 0.05);
    s = one("hitch:mode=invalid");
    ck_assert_int_eq(s.f[0].has_p, 0);
    s = one("ticks:left=16777000,right=4294967295");
    ck_assert(s.f[0].left == 16777000u && s.f[0].right == 4294967295u);
    s = one("theta:scale=1.3");
    s = one("lengths:scale=0.9");
    s = one("hitch-offset:deg=-2,hitch=1");
    ck_assert(s.f[0].value == -2.0 && s.f[0].hitch == 1);
}
END_TEST

START_TEST(test_bad_specs_are_named)
{
    bad("lose:p=0.1", "unknown kind 'lose' (one of: loss, burst");
    bad("loss:p=0.1", "dir: missing");
    bad("loss:dir=sensor", "p: missing");
    bad("loss:dir=sensor,p=2", "p: must be a probability in [0, 1] (got 2)");
    bad("loss:dir=sensor,p=abc", "p: not a number: 'abc'");
    bad("loss:dir=up,p=0.1", "dir: sensor, cmd or both (got 'up')");
    bad("loss:dir=sensor,p=0.1,q=1", "unknown key 'q' for loss (keys: dir, p, from, until)");
    bad("loss:dir=sensor,p=0.1,p=0.2", "p: given twice");
    bad("loss:dir=sensor,p", "'p': not KEY=VALUE");
    bad("loss:", "nothing after ':'");
    bad("burst:dir=sensor,every=100,len=100", "len: must be in (0, every) ms");
    bad("burst:dir=sensor,every=0,len=1", "every: must be > 0 ms");
    bad("loss:dir=sensor,p=0.1,from=5,until=5", "until: must be after from");
    bad("corrupt:dir=sensor,p=0.1,bits=9", "bits: must be an integer in 1..8");
    bad("hitch:mode=noise", "std: missing");
    bad("hitch:mode=stuck,counts=5", "not for mode=stuck");
    bad("hitch:mode=spike,counts=5", "p: missing");
    bad("hitch:mode=stuck,hitch=5", "hitch: must be an integer in 1..4");
    bad("hitch:mode=wobble", "mode: stuck, noise, jump, spike or invalid");
    bad("ticks", "left/right: give at least one start value");
    bad("ticks:left=-1", "left: must be an integer in 0..4294967295");
    bad("theta:scale=0", "scale: must be in [0.2, 5]");
    bad("stop", "at: missing");
    bad("hitch-offset:deg=90", "deg: must be within (-90, 90)");
    bad("silent:frames=cmd", "frames: odom, hitch or all");
}
END_TEST

START_TEST(test_set_is_bounded_and_checked)
{
    marv_sim_fault_set s;
    int i;
    marv_sim_faults_default(&s);
    ck_assert(s.seed == 1u && s.n == 0);
    for (i = 0; i < MARV_SIM_FAULTS_MAX; ++i) {
        ck_assert_int_eq(marv_sim_faults_add(&s, "loss:dir=cmd,p=0", g_err, sizeof(g_err)), 0);
    }
    ck_assert_int_eq(marv_sim_faults_add(&s, "loss:dir=cmd,p=0", g_err, sizeof(g_err)),
                     MARV_SIM_FAULTS_E_FULL);
    ck_assert_ptr_nonnull(strstr(g_err, "too many faults"));
    s = one("loss:dir=sensor,p=0.1");
    ck_assert_int_eq(marv_sim_faults_check(&s, 1, 2, g_err, sizeof(g_err)), 0);
    ck_assert_int_eq(marv_sim_faults_check(&s, 0, 2, g_err, sizeof(g_err)), MARV_SIM_FAULTS_E_MODE);
    ck_assert_ptr_nonnull(strstr(g_err, "a bus fault, live mode only"));
    s = one("hitch:mode=stuck,hitch=3");
    ck_assert_int_eq(marv_sim_faults_check(&s, 0, 2, g_err, sizeof(g_err)), MARV_SIM_FAULTS_E_MODE);
    ck_assert_ptr_nonnull(strstr(g_err, "hitch: 3, but the vehicle has 2 trailers"));
}
END_TEST

/* The canonical text parses back to the same fault. */
START_TEST(test_format_round_trip)
{
    static const char *const specs[] = {
        "loss:dir=sensor,p=0.1", "burst:dir=cmd,every=1000,len=100,phase=20,from=2,until=8",
        "delay:dir=both,ms=30,jitter=10", "dup:dir=cmd,p=0.5", "corrupt:dir=sensor,p=1,bits=3",
        "reorder:dir=both,p=0.25", "silent:frames=all,from=5", "stop:at=4.5",
        "hitch:mode=stuck,hitch=2,from=3", "hitch:mode=noise,std=7.5",
        "hitch:mode=jump,counts=100", "hitch:mode=spike,counts=-200,p=0.05",
        "hitch:mode=invalid,p=0.3,until=9", "ticks:left=16777000,right=5", "theta:scale=1.3",
        "lengths:scale=0.9", "hitch-offset:deg=-2,hitch=1"};
    size_t i;
    for (i = 0; i < sizeof(specs) / sizeof(specs[0]); ++i) {
        char text[MARV_SIM_FAULT_SPEC_MAX], again[MARV_SIM_FAULT_SPEC_MAX];
        marv_sim_fault_set a = one(specs[i]), b;
        const marv_sim_fault *x = &a.f[0], *y;
        ck_assert_int_gt(marv_sim_fault_format(x, text, sizeof(text)), 0);
        b = one(text);
        y = &b.f[0];
        ck_assert_int_gt(marv_sim_fault_format(y, again, sizeof(again)), 0);
        ck_assert_str_eq(text, again);
        ck_assert_msg(x->kind == y->kind && x->dirs == y->dirs && x->frames == y->frames &&
                          x->hitch == y->hitch && x->mode == y->mode && x->bits == y->bits &&
                          x->has_p == y->has_p && x->from_s == y->from_s &&
                          x->until_s == y->until_s && x->p == y->p && x->every_ms == y->every_ms &&
                          x->len_ms == y->len_ms && x->phase_ms == y->phase_ms && x->ms == y->ms &&
                          x->jitter_ms == y->jitter_ms && x->value == y->value &&
                          x->left == y->left && x->right == y->right &&
                          x->has_left == y->has_left && x->has_right == y->has_right,
                      "%s -> %s", specs[i], text);
    }
}
END_TEST

START_TEST(test_plant_and_sensor_faults)
{
    marv_sim_fault_set s;
    marv_sim_plant_params pp;
    marv_sim_sensor_params sp;
    marv_sim_plant_params_default_n(&pp, 2);
    s = one("theta:scale=1.3");
    ck_assert_int_eq(marv_sim_faults_add(&s, "lengths:scale=0.9", g_err, sizeof(g_err)), 0);
    {
        const double th1 = pp.theta[0], th6 = pp.theta[5], l1 = pp.L[1], l2 = pp.L[2];
        const double lh0 = pp.Lh[0];
        marv_sim_faults_apply_plant(&s, &pp);
        ck_assert_double_eq_tol(pp.theta[0], 1.3 * th1, 1e-12);
        ck_assert_double_eq_tol(pp.theta[5], 1.3 * th6, 1e-12);
        ck_assert_double_eq_tol(pp.L[1], 0.9 * l1, 1e-12);
        ck_assert_double_eq_tol(pp.L[2], 0.9 * l2, 1e-12);
        ck_assert_double_eq(pp.Lh[0], lh0); /* the hitch offsets are the mission's */
    }
    marv_sim_sensor_params_default(&sp);
    s = one("ticks:left=16777000");
    ck_assert_int_eq(marv_sim_faults_add(&s, "hitch-offset:deg=2,hitch=2", g_err, sizeof(g_err)), 0);
    marv_sim_faults_apply_sensors(&s, &sp);
    ck_assert_uint_eq(sp.initial_ticks[0], 16777000u);
    ck_assert_uint_eq(sp.initial_ticks[1], 0u);
    ck_assert_double_eq(sp.hitch_offset[1], 0.0);
    ck_assert_double_eq_tol(sp.hitch_offset[2], MARV_SIM_DEG2RAD * 2.0, 1e-12);
}
END_TEST

START_TEST(test_hitch_faults)
{
    marv_sim_fault_set s = one("hitch:mode=stuck,hitch=1,from=1,until=2");
    marv_sim_hitch_faults h;
    uint32_t c[MARV_SIM_MAX_ELEMENTS];
    unsigned valid;
    marv_sim_hitch_faults_init(&h, &s);
    c[1] = 100u, c[2] = 200u;
    marv_sim_hitch_faults_apply(&h, 0.5, 2, 4096u, c, &valid);
    ck_assert(c[1] == 100u && c[2] == 200u); /* before `from` */
    c[1] = 110u;
    marv_sim_hitch_faults_apply(&h, 1.0, 2, 4096u, c, &valid);
    ck_assert_uint_eq(c[1], 110u); /* stuck at the value at `from` */
    c[1] = 150u, c[2] = 250u;
    marv_sim_hitch_faults_apply(&h, 1.5, 2, 4096u, c, &valid);
    ck_assert(c[1] == 110u && c[2] == 250u);
    c[1] = 160u;
    marv_sim_hitch_faults_apply(&h, 2.0, 2, 4096u, c, &valid);
    ck_assert_uint_eq(c[1], 160u); /* free again at `until` */

    s = one("hitch:mode=jump,counts=-300");
    marv_sim_hitch_faults_init(&h, &s);
    c[1] = 100u, c[2] = 4000u;
    marv_sim_hitch_faults_apply(&h, 0.0, 2, 4096u, c, &valid);
    ck_assert(c[1] == 3896u && c[2] == 3700u); /* modulo the resolution */

    s = one("hitch:mode=invalid,hitch=2");
    marv_sim_hitch_faults_init(&h, &s);
    valid = 0x3u;
    c[1] = 100u, c[2] = 200u;
    marv_sim_hitch_faults_apply(&h, 0.0, 2, 4096u, c, &valid);
    ck_assert_uint_eq(valid, 0x1u);
    ck_assert_uint_eq(h.invalid_readings, 1u);

    /* noise: mean about 0, spread as asked, the same draws for the same seed */
    {
        double sum = 0.0, sq = 0.0;
        uint32_t first[8];
        int k;
        s = one("hitch:mode=noise,std=10,hitch=1");
        marv_sim_hitch_faults_init(&h, &s);
        for (k = 0; k < 20000; ++k) {
            double d;
            c[1] = 2048u;
            marv_sim_hitch_faults_apply(&h, 0.0, 1, 4096u, c, &valid);
            d = (double)c[1] - 2048.0;
            sum += d;
            sq += d * d;
            if (k < 8) {
                first[k] = c[1];
            }
        }
        ck_assert_double_lt(fabs(sum / 20000.0), 0.3);
        ck_assert_double_eq_tol(sqrt(sq / 20000.0), 10.0, 0.3);
        marv_sim_hitch_faults_init(&h, &s);
        for (k = 0; k < 8; ++k) {
            c[1] = 2048u;
            marv_sim_hitch_faults_apply(&h, 0.0, 1, 4096u, c, &valid);
            ck_assert_uint_eq(c[1], first[k]);
        }
    }
}
END_TEST

/* ------------------------------------------------------------------ the link */

/* WHEEL_ODOM frame k of a stream (counter k mod 16). */
static marv_can_frame odom(uint32_t k)
{
    marv_msg_wheel_odom od;
    marv_can_frame f;
    memset(&od, 0, sizeof(od));
    od.left_ticks = 1000u * k;
    od.right_ticks = 2000u * k;
    od.counter = (uint8_t)(k & 15u);
    ck_assert_int_eq(marv_proto_pack_wheel_odom(&od, &f), MARV_OK);
    return f;
}

/* n frames every 20 ms through the link (dir sensor); returns the frames out, in order, their
 * release times in t_out (us). */
static int pass(const marv_sim_fault_set *s, int n, marv_can_frame *out, int64_t *t_out)
{
    static marv_sim_link l;
    int k, m = 0;
    int64_t t;
    marv_sim_link_init(&l, s, MARV_SIM_DIR_SENSOR);
    for (t = 0; t <= (int64_t)n * 20000 + 1000000; t += 1000) {
        marv_can_frame f;
        if (t % 20000 == 0 && t / 20000 < n) {
            k = (int)(t / 20000);
            f = odom((uint32_t)k);
            marv_sim_link_push(&l, &f, t, (double)t * 1e-6);
        }
        while (marv_sim_link_pop(&l, t, &f)) {
            out[m] = f;
            t_out[m] = t;
            m++;
        }
    }
    return m;
}

static int same_frame(const marv_can_frame *a, const marv_can_frame *b)
{
    return a->id == b->id && a->len == b->len && memcmp(a->data, b->data, 8) == 0;
}

static marv_can_frame g_out[4096];
static int64_t g_t[4096];

START_TEST(test_link_without_faults_is_a_wire)
{
    marv_sim_fault_set s;
    int m, k;
    marv_sim_faults_default(&s);
    m = pass(&s, 500, g_out, g_t);
    ck_assert_int_eq(m, 500);
    for (k = 0; k < m; ++k) {
        marv_can_frame f = odom((uint32_t)k);
        ck_assert(same_frame(&g_out[k], &f));
        ck_assert_int_eq(g_t[k], (int64_t)k * 20000);
    }
    /* a fault of the other direction leaves this one alone */
    s = one("loss:dir=cmd,p=1");
    ck_assert_int_eq(pass(&s, 500, g_out, g_t), 500);
}
END_TEST

START_TEST(test_link_loss_is_seeded)
{
    marv_sim_fault_set s = one("loss:dir=sensor,p=0.1");
    int m1, m2, m3, k;
    static marv_can_frame a[4096];
    m1 = pass(&s, 4000, a, g_t);
    ck_assert_int_ge(m1, 3500); /* 3600 expected, 19 sigma = 18.97 */
    ck_assert_int_le(m1, 3700);
    m2 = pass(&s, 4000, g_out, g_t);
    ck_assert_int_eq(m1, m2);
    for (k = 0; k < m1; ++k) {
        ck_assert(same_frame(&a[k], &g_out[k]));
    }
    s.seed = 2u;
    m3 = pass(&s, 4000, g_out, g_t);
    {
        int differ = m3 != m1;
        for (k = 0; !differ && k < m1; ++k) {
            differ = !same_frame(&a[k], &g_out[k]);
        }
        ck_assert(differ);
    }
    /* the window: nothing lost before 2 s or after 4 s */
    s = one("loss:dir=sensor,p=1,from=2,until=4");
    ck_assert_int_eq(pass(&s, 500, g_out, g_t), 500 - 100);
}
END_TEST

START_TEST(test_link_burst)
{
    /* every 1000 ms lose 100 ms: frames at 0, 20, ..., 80 ms of each second lost */
    marv_sim_fault_set s = one("burst:dir=sensor,every=1000,len=100");
    int m = pass(&s, 500, g_out, g_t), k;
    ck_assert_int_eq(m, 500 - 10 * 5);
    for (k = 0; k < m; ++k) {
        ck_assert_int_ge(g_t[k] % 1000000, 100000);
    }
}
END_TEST

START_TEST(test_link_delay_jitter_keeps_order)
{
    marv_sim_fault_set s = one("delay:dir=sensor,ms=30,jitter=15");
    marv_proto_checker chk;
    int m = pass(&s, 1000, g_out, g_t), k;
    double sum = 0.0, lo = 1e9, hi = -1e9;
    ck_assert_int_eq(m, 1000);
    ck_assert_int_eq(marv_proto_checker_init_default(&chk, MARV_PROTO_ID_WHEEL_ODOM), MARV_OK);
    for (k = 0; k < m; ++k) {
        marv_can_frame f = odom((uint32_t)k);
        const double late = (double)(g_t[k] - (int64_t)k * 20000) * 1e-3;
        ck_assert(same_frame(&g_out[k], &f)); /* in order */
        ck_assert_int_eq(marv_proto_checker_check(&chk, &g_out[k], (uint32_t)(g_t[k] / 1000)),
                         MARV_OK);
        sum += late;
        lo = late < lo ? late : lo;
        hi = late > hi ? late : hi;
    }
    ck_assert_double_ge(lo, 15.0);
    ck_assert_double_le(hi, 46.0); /* 45 ms and the 1-ms polling of this test */
    ck_assert_double_eq_tol(sum / m, 30.5, 1.5);
    ck_assert_double_lt(lo, 18.0);
    ck_assert_double_gt(hi, 42.0);
}
END_TEST

/* Duplicates, corrupted and reordered frames against the receiver's checker: every
 * duplicate is rejected as repeated, every 1- or 2-bit corruption by the CRC, every frame
 * sent after its successor as stale; the good frames pass. */
START_TEST(test_link_frames_the_checker_rejects)
{
    marv_sim_fault_set s;
    marv_proto_checker chk;
    static marv_sim_link l;
    int m, k, bits;
    s = one("dup:dir=sensor,p=0.3");
    m = pass(&s, 1000, g_out, g_t);
    marv_sim_link_init(&l, &s, MARV_SIM_DIR_SENSOR);
    ck_assert_int_gt(m, 1250);
    ck_assert_int_eq(marv_proto_checker_init_default(&chk, MARV_PROTO_ID_WHEEL_ODOM), MARV_OK);
    for (k = 0; k < m; ++k) {
        (void)marv_proto_checker_check(&chk, &g_out[k], (uint32_t)(g_t[k] / 1000));
    }
    ck_assert_uint_eq(chk.stats.accepted, 1000u);
    ck_assert_uint_eq(chk.stats.repeated, (unsigned)(m - 1000));

    for (bits = 1; bits <= 2; ++bits) {
        char spec[64];
        snprintf(spec, sizeof(spec), "corrupt:dir=sensor,p=0.2,bits=%d", bits);
        s = one(spec);
        m = pass(&s, 2000, g_out, g_t);
        ck_assert_int_eq(m, 2000);
        ck_assert_int_eq(marv_proto_checker_init_default(&chk, MARV_PROTO_ID_WHEEL_ODOM), MARV_OK);
        for (k = 0; k < m; ++k) {
            marv_can_frame f = odom((uint32_t)k);
            const int same = same_frame(&g_out[k], &f);
            const int rc = marv_proto_checker_check(&chk, &g_out[k], (uint32_t)(g_t[k] / 1000));
            ck_assert_int_eq(rc, same ? MARV_OK : MARV_PROTO_E_CRC);
        }
        ck_assert_int_gt((int)chk.stats.bad_crc, 300);
        ck_assert_uint_eq(chk.stats.accepted + chk.stats.bad_crc, 2000u);
    }

    s = one("reorder:dir=sensor,p=0.1");
    m = pass(&s, 2000, g_out, g_t);
    ck_assert_int_eq(m, 2000);
    ck_assert_int_eq(marv_proto_checker_init_default(&chk, MARV_PROTO_ID_WHEEL_ODOM), MARV_OK);
    {
        int swapped = 0;
        for (k = 0; k < m; ++k) {
            (void)marv_proto_checker_check(&chk, &g_out[k], (uint32_t)(g_t[k] / 1000));
            if (k > 0 && ((g_out[k].data[6] >> 4) & 15) == (((g_out[k - 1].data[6] >> 4) + 15) & 15)) {
                swapped++;
            }
        }
        ck_assert_int_gt(swapped, 100);
        ck_assert_uint_eq(chk.stats.stale, (unsigned)swapped);
        ck_assert_uint_eq(chk.stats.accepted, (unsigned)(2000 - swapped));
    }
}
END_TEST

START_TEST(test_silent_and_stop)
{
    marv_sim_fault_set s = one("silent:frames=odom,from=5,until=6");
    ck_assert_int_eq(marv_sim_faults_silent(&s, MARV_PROTO_ID_WHEEL_ODOM, 4.99), 0);
    ck_assert_int_eq(marv_sim_faults_silent(&s, MARV_PROTO_ID_WHEEL_ODOM, 5.0), 1);
    ck_assert_int_eq(marv_sim_faults_silent(&s, MARV_PROTO_ID_HITCH, 5.0), 0);
    ck_assert_int_eq(marv_sim_faults_silent(&s, MARV_PROTO_ID_WHEEL_ODOM, 6.0), 0);
    s = one("stop:at=3");
    ck_assert_int_eq(marv_sim_faults_add(&s, "stop:at=1", g_err, sizeof(g_err)), 0);
    ck_assert_double_eq(marv_sim_faults_next_stop(&s, 0.0), 1.0);
    ck_assert_double_eq(marv_sim_faults_next_stop(&s, 1.5), 3.0);
    ck_assert(marv_sim_faults_next_stop(&s, 3.5) == HUGE_VAL);
}
END_TEST

/* The scenario's "faults" object: strings and objects, the canonical JSON keeps them (and
 * reads back the same), and a scenario without faults writes no "faults" key. */
START_TEST(test_scenario_key)
{
    static const char text[] =
        "{\"name\": \"f\", \"path\": {\"type\": \"circle\", \"r_m\": 3}, "
        "\"speed_mps\": -0.35, \"duration_s\": 5, \"sensors\": \"encoders\", "
        "\"initial\": {\"x_m\": 3, \"y_m\": 0, \"heading_deg\": 90}, "
        "\"faults\": {\"seed\": 7, \"inject\": [\"loss:dir=sensor,p=0.1\", "
        "{\"kind\": \"hitch\", \"mode\": \"stuck\", \"hitch\": 2, \"from\": 3.5}]}}";
    marv_sim_scenario_set a, b;
    char *json, spec[MARV_SIM_FAULT_SPEC_MAX];
    ck_assert_int_eq(marv_sim_scenario_parse(text, strlen(text), "t", &a, g_err, sizeof(g_err)), 0);
    ck_assert_int_eq(a.cases[0].faults.n, 2);
    ck_assert(a.cases[0].faults.seed == 7u);
    marv_sim_fault_format(&a.cases[0].faults.f[1], spec, sizeof(spec));
    ck_assert_str_eq(spec, "hitch:mode=stuck,hitch=2,from=3.5");
    json = marv_sim_scenario_to_json(&a.cases[0]);
    ck_assert_ptr_nonnull(json);
    ck_assert_ptr_nonnull(strstr(json, "\"faults\":{\"seed\":7,\"inject\":[\"loss:dir=sensor,"
                                       "p=0.1\",\"hitch:mode=stuck,hitch=2,from=3.5\"]}"));
    ck_assert_int_eq(marv_sim_scenario_parse(json, strlen(json), "t", &b, g_err, sizeof(g_err)), 0);
    ck_assert_int_eq(b.cases[0].faults.n, 2);
    ck_assert(b.cases[0].faults.seed == 7u);
    ck_assert(b.cases[0].faults.f[0].p == 0.1 && b.cases[0].faults.f[1].from_s == 3.5);
    free(json);
    marv_sim_scenario_set_free(&b);
    a.cases[0].faults.n = 0;
    a.cases[0].faults.seed = 1u;
    json = marv_sim_scenario_to_json(&a.cases[0]);
    ck_assert_ptr_null(strstr(json, "faults"));
    free(json);
    marv_sim_scenario_set_free(&a);
}
END_TEST

static Suite *faults_suite(void)
{
    Suite *su = suite_create("faults");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, test_parse_every_kind);
    tcase_add_test(tc, test_bad_specs_are_named);
    tcase_add_test(tc, test_set_is_bounded_and_checked);
    tcase_add_test(tc, test_format_round_trip);
    tcase_add_test(tc, test_plant_and_sensor_faults);
    tcase_add_test(tc, test_hitch_faults);
    tcase_add_test(tc, test_link_without_faults_is_a_wire);
    tcase_add_test(tc, test_link_loss_is_seeded);
    tcase_add_test(tc, test_link_burst);
    tcase_add_test(tc, test_link_delay_jitter_keeps_order);
    tcase_add_test(tc, test_link_frames_the_checker_rejects);
    tcase_add_test(tc, test_silent_and_stop);
    tcase_add_test(tc, test_scenario_key);
    suite_add_tcase(su, tc);
    return su;
}

int main(void)
{
    SRunner *sr = srunner_create(faults_suite());
    int failed;
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}

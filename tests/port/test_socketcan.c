/* Tests of the SocketCAN transport.
 *
 * Where the kernel has no SocketCAN (socket(PF_CAN) fails with EAFNOSUPPORT, like this
 * project's CI host): the transport must say so clearly (MARV_CAN_NO_SOCKETCAN_MSG, checked
 * here against an independent socket() call); the test then exits 77 (ctest: skipped).
 * Where the interface (MARV_TEST_CANIF, default vcan0) is missing: exit 77 as well.
 * Where it exists (e.g. inside the user-mode-linux guest): real frames through the kernel with
 * receive filters, kernel time stamps, own-message reception, error frames decoded, receive
 * overflow counted, wrong interfaces and an interface that is down (created with `ip link`
 * when the test runs as root) reported. */
#define _GNU_SOURCE
#include <check.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>

#include "marv_linux/can_transport.h"

static const char *ifname;

static void open_ok(marv_can_transport *t, const marv_can_options *o)
{
    const int rc = marv_can_open_socketcan(t, ifname, o);
    ck_assert_msg(rc == 0, "open %s: %d %s", ifname, rc, marv_can_error(t));
}

static marv_can_frame frame(uint32_t id, uint8_t len, uint8_t fill)
{
    marv_can_frame f;
    memset(&f, 0, sizeof f);
    f.id = id;
    f.len = len;
    memset(f.data, fill, len);
    return f;
}

/* Drain whatever is queued (other tests' leftovers). */
static void drain(marv_can_transport *t)
{
    marv_can_msg m;
    while (marv_can_recv(t, &m, 10) > 0) {
    }
}

START_TEST(test_frames_filters_timestamps)
{
    marv_can_transport tx, rx_cmd, rx_all_marv;
    marv_can_options o_tx, o_cmd;
    marv_can_msg m;
    marv_can_frame f;
    const uint32_t cmd_only[] = {MARV_PROTO_ID_WHEEL_CMD};
    int64_t t0, t1;
    marv_can_default_options(&o_tx);
    o_tx.accept_all = 1;
    marv_can_default_options(&o_cmd);
    o_cmd.ids = cmd_only;
    o_cmd.n_ids = 1u;
    open_ok(&tx, &o_tx);
    open_ok(&rx_cmd, &o_cmd);
    open_ok(&rx_all_marv, NULL);
    drain(&rx_cmd);
    drain(&rx_all_marv);

    t0 = marv_can_now_us();
    {
        const marv_msg_wheel_cmd c = {250, -250, 1u, 1u};
        ck_assert_int_eq(marv_proto_pack_wheel_cmd(&c, &f), MARV_OK);
    }
    ck_assert_int_eq(marv_can_send(&tx, &f), 0);
    {
        marv_can_frame g = frame(0x555u, 2u, 0x55u); /* not a marv frame */
        ck_assert_int_eq(marv_can_send(&tx, &g), 0);
        g = frame(0x100u | 0x10000000u, 1u, 0x11u); /* extended, low bits equal WHEEL_CMD */
        ck_assert_int_eq(marv_can_send(&tx, &g), 0);
        g = frame(MARV_PROTO_ID_HITCH, 8u, 0x22u);
        ck_assert_int_eq(marv_can_send(&tx, &g), 0);
    }
    /* the WHEEL_CMD-only socket gets exactly the command, with a kernel time stamp */
    ck_assert_int_eq(marv_can_recv(&rx_cmd, &m, 1000), 1);
    t1 = marv_can_now_us();
    ck_assert_uint_eq(m.frame.id, MARV_PROTO_ID_WHEEL_CMD);
    ck_assert_uint_eq(m.frame.len, 8u);
    ck_assert_mem_eq(m.frame.data, f.data, 8u);
    ck_assert_uint_eq(m.flags, MARV_CAN_F_TS_KERNEL);
    ck_assert_msg(m.t_us >= t0 - 1000 && m.t_us <= t1 + 1000, "stamp %lld not in [%lld, %lld]",
                  (long long)m.t_us, (long long)t0, (long long)t1);
    ck_assert_int_eq(marv_can_recv(&rx_cmd, &m, 50), 0);
    /* the default filter (every marv frame) gets the command and HITCH only */
    ck_assert_int_eq(marv_can_recv(&rx_all_marv, &m, 1000), 1);
    ck_assert_uint_eq(m.frame.id, MARV_PROTO_ID_WHEEL_CMD);
    ck_assert_int_eq(marv_can_recv(&rx_all_marv, &m, 1000), 1);
    ck_assert_uint_eq(m.frame.id, MARV_PROTO_ID_HITCH);
    ck_assert_uint_eq(m.frame.data[7], 0x22u);
    ck_assert_int_eq(marv_can_recv(&rx_all_marv, &m, 50), 0);
    /* the sender does not see its own frames unless asked */
    ck_assert_int_eq(marv_can_recv(&tx, &m, 50), 0);
    ck_assert_uint_eq(marv_can_get_stats(&tx)->tx_frames, 4u);
    ck_assert_int_eq(marv_can_link_up(&tx), 1);
    marv_can_close(&tx);
    marv_can_close(&rx_cmd);
    marv_can_close(&rx_all_marv);
}
END_TEST

START_TEST(test_extended_and_own)
{
    marv_can_transport a, b;
    marv_can_options oa, ob;
    marv_can_msg m;
    marv_can_frame f = frame(0x1ABCDEF0u, 3u, 0x77u);
    marv_can_default_options(&oa);
    oa.accept_all = 1;
    oa.recv_own = 1;
    marv_can_default_options(&ob);
    ob.accept_all = 1;
    open_ok(&a, &oa);
    open_ok(&b, &ob);
    drain(&a);
    drain(&b);
    ck_assert_int_eq(marv_can_send(&a, &f), 0);
    ck_assert_int_eq(marv_can_recv(&b, &m, 1000), 1);
    ck_assert_uint_eq(m.frame.id, 0x1ABCDEF0u);
    ck_assert_uint_eq(m.flags & MARV_CAN_F_EXT, MARV_CAN_F_EXT);
    ck_assert_int_eq(marv_can_recv(&a, &m, 1000), 1); /* own message */
    ck_assert_uint_eq(m.frame.id, 0x1ABCDEF0u);
    marv_can_close(&a);
    marv_can_close(&b);
}
END_TEST

/* An error frame (sent here through a raw socket, as a driver would deliver it) is decoded. */
START_TEST(test_error_frame_decoded)
{
    marv_can_transport rx;
    marv_can_msg m;
    struct can_frame cf;
    struct sockaddr_can addr;
    struct ifreq ifr;
    int s, rc;
    open_ok(&rx, NULL);
    drain(&rx);
    s = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    ck_assert_int_ge(s, 0);
    memset(&ifr, 0, sizeof ifr);
    snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", ifname);
    ck_assert_int_eq(ioctl(s, SIOCGIFINDEX, &ifr), 0);
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    ck_assert_int_eq(bind(s, (struct sockaddr *)&addr, sizeof addr), 0);
    memset(&cf, 0, sizeof cf);
    cf.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF | CAN_ERR_CRTL;
    cf.len = CAN_ERR_DLC;
    cf.data[1] = CAN_ERR_CRTL_TX_PASSIVE;
    ck_assert_int_eq((int)write(s, &cf, sizeof cf), (int)sizeof cf);
    rc = marv_can_recv(&rx, &m, 1000);
    if (rc == 0) {
        /* some kernels do not loop user-sent error frames back: nothing to check */
        fprintf(stderr, "note: error frame not looped back by this kernel\n");
    } else {
        ck_assert_int_eq(rc, 2);
        ck_assert_uint_eq(m.flags & MARV_CAN_F_ERR, MARV_CAN_F_ERR);
        ck_assert_ptr_nonnull(strstr(marv_can_status(&rx), "bus-off"));
        ck_assert_ptr_nonnull(strstr(marv_can_status(&rx), "tx-error-passive"));
        ck_assert_int_eq(rx.bus_off, 1);
        ck_assert_uint_eq(marv_can_get_stats(&rx)->rx_error_frames, 1u);
    }
    close(s);
    marv_can_close(&rx);
}
END_TEST

/* A receiver that does not read loses frames; the kernel's drop count is reported. */
START_TEST(test_rx_overflow_counted)
{
    marv_can_transport tx, rx;
    marv_can_options o;
    marv_can_msg m;
    marv_can_frame f = frame(MARV_PROTO_ID_HITCH, 8u, 0x01u);
    int i, got = 0, rc;
    marv_can_default_options(&o);
    o.send_timeout_ms = 1000;
    open_ok(&tx, &o);
    open_ok(&rx, NULL);
    drain(&rx);
    for (i = 0; i < 20000; ++i) {
        rc = marv_can_send(&tx, &f);
        ck_assert_msg(rc == 0, "send %d: %s", i, marv_can_error(&tx));
    }
    while ((rc = marv_can_recv(&rx, &m, 100)) == 1) {
        ++got;
    }
    ck_assert_int_eq(rc, 0);
    ck_assert_int_gt(got, 0);
    ck_assert_int_lt(got, 20000);
    /* the kernel stamps its drop count on frames queued after the drops: one more frame */
    ck_assert_int_eq(marv_can_send(&tx, &f), 0);
    ck_assert_int_eq(marv_can_recv(&rx, &m, 1000), 1);
    ck_assert_uint_eq(marv_can_get_stats(&rx)->rx_kernel_dropped, (uint64_t)(20000 - got));
    fprintf(stderr, "overflow: received %d, kernel dropped %llu, sender retries %llu\n", got,
            (unsigned long long)marv_can_get_stats(&rx)->rx_kernel_dropped,
            (unsigned long long)marv_can_get_stats(&tx)->tx_retries);
    marv_can_close(&tx);
    marv_can_close(&rx);
}
END_TEST

START_TEST(test_wrong_interfaces)
{
    marv_can_transport t;
    ck_assert_int_eq(marv_can_open_socketcan(&t, "nocan9", NULL), MARV_CAN_E_NODEV);
    ck_assert_ptr_nonnull(strstr(marv_can_error(&t), "ip link add dev nocan9 type vcan"));
    ck_assert_int_eq(marv_can_open_socketcan(&t, "lo", NULL), MARV_CAN_E_NOTCAN);
    ck_assert_ptr_nonnull(strstr(marv_can_error(&t), "not a CAN interface"));
    ck_assert_int_eq(marv_can_open(&t, "can:nocan9", NULL), MARV_CAN_E_NODEV);
}
END_TEST

START_TEST(test_interface_down)
{
    marv_can_transport t;
    marv_can_msg m;
    marv_can_frame f = frame(MARV_PROTO_ID_WHEEL_CMD, 8u, 0u);
    int rc;
    if (system("ip link add dev marvdn0 type vcan 2>/dev/null") != 0) {
        fprintf(stderr, "note: cannot create marvdn0 (not root?): interface-down test skipped\n");
        return;
    }
    rc = marv_can_open_socketcan(&t, "marvdn0", NULL);
    ck_assert_int_eq(rc, MARV_CAN_E_DOWN);
    ck_assert_ptr_nonnull(strstr(marv_can_error(&t), "ip link set up marvdn0"));
    ck_assert_int_eq(system("ip link set up marvdn0"), 0);
    ck_assert_int_eq(marv_can_open_socketcan(&t, "marvdn0", NULL), 0);
    ck_assert_int_eq(marv_can_link_up(&t), 1);
    ck_assert_int_eq(system("ip link set down marvdn0"), 0);
    ck_assert_int_eq(marv_can_link_up(&t), 0);
    ck_assert_int_eq(marv_can_recv(&t, &m, 200), MARV_CAN_E_DOWN);
    ck_assert_int_eq(marv_can_send(&t, &f), MARV_CAN_E_DOWN);
    ck_assert_ptr_nonnull(strstr(marv_can_error(&t), "down"));
    marv_can_close(&t);
    ck_assert_int_eq(system("ip link del dev marvdn0"), 0);
}
END_TEST

static Suite *socketcan_suite(void)
{
    Suite *s = suite_create("socketcan");
    TCase *tc = tcase_create(ifname);
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_frames_filters_timestamps);
    tcase_add_test(tc, test_extended_and_own);
    tcase_add_test(tc, test_error_frame_decoded);
    tcase_add_test(tc, test_rx_overflow_counted);
    tcase_add_test(tc, test_wrong_interfaces);
    tcase_add_test(tc, test_interface_down);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    marv_can_transport t;
    SRunner *sr;
    int failed, rc, s, err;
    ifname = getenv("MARV_TEST_CANIF");
    if (ifname == NULL || ifname[0] == '\0') {
        ifname = "vcan0";
    }
    /* independent probe of the kernel */
    s = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    err = errno;
    if (s >= 0) {
        close(s);
    }
    rc = marv_can_open_socketcan(&t, ifname, NULL);
    if (s < 0 && err == EAFNOSUPPORT) {
        if (rc != MARV_CAN_E_NOSUPPORT ||
            strcmp(marv_can_error(&t), MARV_CAN_NO_SOCKETCAN_MSG) != 0) {
            fprintf(stderr, "FAIL: kernel has no PF_CAN but the transport said %d '%s'\n", rc,
                    marv_can_error(&t));
            return EXIT_FAILURE;
        }
        if (strstr(marv_can_error(&t), "CONFIG_CAN") == NULL ||
            strstr(marv_can_error(&t), "SLCAN") == NULL) {
            fprintf(stderr, "FAIL: message lacks the hints: %s\n", marv_can_error(&t));
            return EXIT_FAILURE;
        }
        printf("SKIP: %s (verified clear error: \"%s\")\n", strerror(err), marv_can_error(&t));
        return 77;
    }
    if (rc == MARV_CAN_E_NODEV || rc == MARV_CAN_E_DOWN || rc == MARV_CAN_E_NOSUPPORT) {
        printf("SKIP: %s\n", marv_can_error(&t));
        return 77;
    }
    if (rc != 0) {
        fprintf(stderr, "FAIL: open %s: %s\n", ifname, marv_can_error(&t));
        return EXIT_FAILURE;
    }
    marv_can_close(&t);
    sr = srunner_create(socketcan_suite());
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}

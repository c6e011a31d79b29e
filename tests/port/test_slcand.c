/* Linux's slcand attaches our SLCAN line to SocketCAN: the transport in the adapter (device)
 * role owns a pty master; `slcand -o -c -s6 -F <slave> marvsl0` opens the slave, sends its
 * set-up commands (answered by the transport) and turns the line into the interface marvsl0.
 * Frames then pass both ways: SocketCAN socket on marvsl0 <-> kernel slcan <-> pty <-> us.
 * Needs SocketCAN with the slcan driver, slcand (can-utils) and root; exits 77 (skip) where
 * any of these is missing (e.g. on a host kernel without CAN). */
#define _GNU_SOURCE
#include <check.h>
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "marv_linux/can_transport.h"

#define IFACE "marvsl0"

static pid_t slcand_pid = -1;

static void stop_slcand(void)
{
    if (slcand_pid > 0) {
        kill(slcand_pid, SIGTERM);
        waitpid(slcand_pid, NULL, 0);
        slcand_pid = -1;
    }
}

START_TEST(test_slcand_attach)
{
    marv_can_transport dev, sock;
    marv_can_options od;
    marv_can_msg m;
    marv_can_frame f;
    char path[128];
    int master, slave, i, up = 0;
    marv_can_default_options(&od);
    od.slcan_device = 1;
    od.accept_all = 1;
    ck_assert_int_eq(marv_slcan_openpty(&master, &slave, path, sizeof path, NULL, 0u), 0);
    ck_assert_int_eq(marv_can_open_slcan_fd(&dev, master, "pty-master", &od), 0);
    slcand_pid = fork();
    ck_assert_int_ge(slcand_pid, 0);
    if (slcand_pid == 0) {
        execlp("slcand", "slcand", "-o", "-c", "-s6", "-F", path, IFACE, (char *)NULL);
        _exit(127);
    }
    /* keep our slave descriptor until slcand has the line, else the master reads EIO (hang-up)
     * meanwhile; answer slcand's commands while waiting for the interface (10 s at most) */
    for (i = 0; i < 1000 && !up; ++i) {
        struct stat st;
        if (marv_can_recv(&dev, &m, 10) < 0) {
            struct timespec ts = {0, 10000000L};
            nanosleep(&ts, NULL);
        }
        up = stat("/sys/class/net/" IFACE, &st) == 0;
    }
    close(slave);
    ck_assert_msg(up, "slcand did not create " IFACE);
    ck_assert_uint_ge(marv_can_get_stats(&dev)->slcan_commands, 3u); /* C, S6, O */
    ck_assert_int_eq(system("ip link set up " IFACE), 0);
    for (i = 0; i < 50; ++i) {
        if (marv_can_open_socketcan(&sock, IFACE, NULL) == 0) {
            break;
        }
        (void)marv_can_recv(&dev, &m, 10);
    }
    ck_assert_msg(sock.kind == MARV_CAN_SOCKETCAN, "open " IFACE ": %s", marv_can_error(&sock));

    /* serial -> SocketCAN */
    {
        const marv_msg_wheel_odom o = {123456u, 654321u, 1u, 0u, 0u, 0u, 7u};
        marv_msg_wheel_odom back;
        ck_assert_int_eq(marv_proto_pack_wheel_odom(&o, &f), MARV_OK);
        ck_assert_int_eq(marv_can_send(&dev, &f), 0);
        ck_assert_int_eq(marv_can_recv(&sock, &m, 2000), 1);
        ck_assert_uint_eq(m.frame.id, MARV_PROTO_ID_WHEEL_ODOM);
        ck_assert_int_eq(marv_proto_unpack_wheel_odom(&m.frame, &back), MARV_OK);
        ck_assert_uint_eq(back.left_ticks, 123456u);
        ck_assert_uint_eq(back.counter, 7u);
    }
    /* SocketCAN -> serial */
    {
        const marv_msg_wheel_cmd c = {-321, 123, 1u, 2u};
        ck_assert_int_eq(marv_proto_pack_wheel_cmd(&c, &f), MARV_OK);
        ck_assert_int_eq(marv_can_send(&sock, &f), 0);
        for (i = 0; i < 20; ++i) {
            const int rc = marv_can_recv(&dev, &m, 100);
            if (rc == 1) {
                break;
            }
        }
        ck_assert_uint_eq(m.frame.id, MARV_PROTO_ID_WHEEL_CMD);
        ck_assert_mem_eq(m.frame.data, f.data, 8u);
    }
    ck_assert_uint_eq(marv_can_get_stats(&dev)->rx_malformed, 0u);
    marv_can_close(&sock);
    stop_slcand();
    marv_can_close(&dev);
}
END_TEST

int main(void)
{
    marv_can_transport t;
    SRunner *sr;
    Suite *s;
    TCase *tc;
    int failed, rc, fd;
    fd = socket(PF_CAN, SOCK_RAW, 1 /* CAN_RAW */);
    if (fd < 0) {
        rc = marv_can_open_socketcan(&t, "vcan0", NULL);
        printf("SKIP: %s\n", rc != 0 ? marv_can_error(&t) : strerror(errno));
        return 77;
    }
    close(fd);
    if (system("command -v slcand >/dev/null 2>&1") != 0) {
        printf("SKIP: slcand (can-utils) not installed\n");
        return 77;
    }
    if (geteuid() != 0) {
        printf("SKIP: slcand needs root\n");
        return 77;
    }
    if (access("/sys/module/slcan", F_OK) != 0 &&
        system("modprobe slcan >/dev/null 2>&1") != 0) {
        printf("SKIP: kernel has no slcan driver (CONFIG_CAN_SLCAN)\n");
        return 77;
    }
    s = suite_create("slcand");
    tc = tcase_create("attach");
    tcase_set_timeout(tc, 30);
    tcase_add_test(tc, test_slcand_attach);
    suite_add_tcase(s, tc);
    sr = srunner_create(s);
    srunner_set_fork_status(sr, CK_NOFORK); /* the slcand child is ours to stop */
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    stop_slcand();
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}

/* SocketCAN (CAN_RAW) back-end of the Linux CAN transport. See marv_linux/can_transport.h. */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <net/if.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <sys/uio.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <linux/if_arp.h>

#include "can_internal.h"

#ifndef SO_RXQ_OVFL
#define SO_RXQ_OVFL 40
#endif

static int fail_errno(marv_can_transport *t, int err, const char *what)
{
    int code = MARV_CAN_E_IO;
    if (err == EACCES || err == EPERM) {
        code = MARV_CAN_E_PERM;
    } else if (err == ENETDOWN) {
        return marv_can_fail(t, MARV_CAN_E_DOWN, "%s: CAN interface %s is down (ip link set up %s)",
                             what, t->name, t->name);
    } else if (err == ENODEV || err == ENXIO) {
        return marv_can_fail(t, MARV_CAN_E_NODEV, "%s: CAN interface %s has gone", what, t->name);
    }
    return marv_can_fail(t, code, "%s on %s: %s", what, t->name, strerror(err));
}

int marv_can_open_socketcan(marv_can_transport *t, const char *ifname, const marv_can_options *o)
{
    struct ifreq ifr;
    struct sockaddr_can addr;
    struct can_filter filters[MARV_CAN_MAX_IDS];
    int fd, rc, one = 1;
    can_err_mask_t err_mask;

    if (t == NULL) {
        return MARV_CAN_E_PARAM;
    }
    memset(t, 0, sizeof *t);
    t->fd = -1;
    if (ifname == NULL || ifname[0] == '\0' || strlen(ifname) >= IFNAMSIZ) {
        return marv_can_fail(t, MARV_CAN_E_PARAM, "invalid CAN interface name '%s'",
                             ifname ? ifname : "(null)");
    }
    (void)snprintf(t->name, sizeof t->name, "%s", ifname);
    rc = marv_can_apply_options(t, o);
    if (rc != 0) {
        return rc;
    }
    err_mask = (o != NULL) ? (o->err_mask & CAN_ERR_MASK) : MARV_CAN_ERR_MASK_DEFAULT;

    fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (fd < 0) {
        const int err = errno;
        if (err == EAFNOSUPPORT) {
            return marv_can_fail(t, MARV_CAN_E_NOSUPPORT, "%s", MARV_CAN_NO_SOCKETCAN_MSG);
        }
        if (err == EPROTONOSUPPORT) {
            return marv_can_fail(t, MARV_CAN_E_NOSUPPORT,
                                 "this kernel has CAN but no CAN_RAW protocol (modprobe can-raw)");
        }
        return fail_errno(t, err, "socket(PF_CAN, SOCK_RAW, CAN_RAW)");
    }

    memset(&ifr, 0, sizeof ifr);
    (void)snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", ifname);
    if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
        const int err = errno;
        close(fd);
        if (err == ENODEV) {
            return marv_can_fail(t, MARV_CAN_E_NODEV,
                                 "no CAN interface %s (create a virtual one: ip link add dev %s "
                                 "type vcan && ip link set up %s)",
                                 ifname, ifname, ifname);
        }
        return fail_errno(t, err, "SIOCGIFINDEX");
    }
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;

    memset(&ifr, 0, sizeof ifr);
    (void)snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", ifname);
    if (ioctl(fd, SIOCGIFHWADDR, &ifr) == 0 && ifr.ifr_hwaddr.sa_family != ARPHRD_CAN) {
        close(fd);
        return marv_can_fail(t, MARV_CAN_E_NOTCAN, "%s is not a CAN interface (type %u)", ifname,
                             (unsigned)ifr.ifr_hwaddr.sa_family);
    }
    memset(&ifr, 0, sizeof ifr);
    (void)snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", ifname);
    if (ioctl(fd, SIOCGIFFLAGS, &ifr) < 0) {
        const int err = errno;
        close(fd);
        return fail_errno(t, err, "SIOCGIFFLAGS");
    }
    if ((ifr.ifr_flags & IFF_UP) == 0) {
        close(fd);
        return marv_can_fail(t, MARV_CAN_E_DOWN, "CAN interface %s is down (ip link set up %s)",
                             ifname, ifname);
    }

    if (!t->accept_all) {
        for (size_t i = 0u; i < t->n_ids; ++i) {
            filters[i].can_id = t->ids[i];
            filters[i].can_mask = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
        }
        /* n_ids == 0: an empty filter list receives no data frames (error frames still). */
        if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, t->n_ids ? filters : NULL,
                       (socklen_t)(t->n_ids * sizeof filters[0])) < 0) {
            const int err = errno;
            close(fd);
            return fail_errno(t, err, "setsockopt(CAN_RAW_FILTER)");
        }
    }
    if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0) {
        const int err = errno;
        close(fd);
        return fail_errno(t, err, "setsockopt(CAN_RAW_ERR_FILTER)");
    }
    if (o != NULL && o->recv_own) {
        if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &one, sizeof one) < 0) {
            const int err = errno;
            close(fd);
            return fail_errno(t, err, "setsockopt(CAN_RAW_RECV_OWN_MSGS)");
        }
    }
    if (setsockopt(fd, SOL_SOCKET, SO_TIMESTAMP, &one, sizeof one) < 0) {
        const int err = errno;
        close(fd);
        return fail_errno(t, err, "setsockopt(SO_TIMESTAMP)");
    }
    /* Drop counter; not fatal where unsupported. */
    (void)setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one);

    if (bind(fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
        const int err = errno;
        close(fd);
        if (err == ENODEV) {
            return marv_can_fail(t, MARV_CAN_E_NOTCAN, "%s is not a CAN interface", ifname);
        }
        return fail_errno(t, err, "bind");
    }
    t->fd = fd;
    t->kind = MARV_CAN_SOCKETCAN;
    return 0;
}

int marv_socketcan_link_up(marv_can_transport *t)
{
    struct ifreq ifr;
    memset(&ifr, 0, sizeof ifr);
    memcpy(ifr.ifr_name, t->name, strnlen(t->name, IFNAMSIZ - 1));
    if (ioctl(t->fd, SIOCGIFFLAGS, &ifr) < 0) {
        return fail_errno(t, errno, "SIOCGIFFLAGS");
    }
    if ((ifr.ifr_flags & IFF_UP) == 0) {
        marv_can_fail(t, MARV_CAN_E_DOWN, "CAN interface %s is down (ip link set up %s)", t->name,
                      t->name);
        return 0;
    }
    return 1;
}

int marv_socketcan_send(marv_can_transport *t, const marv_can_frame *f)
{
    struct can_frame cf;
    const int64_t deadline = marv_can_mono_ms() + t->send_timeout_ms;
    long backoff_us = 100;

    memset(&cf, 0, sizeof cf);
    cf.can_id = (f->id > CAN_SFF_MASK) ? ((f->id & CAN_EFF_MASK) | CAN_EFF_FLAG) : f->id;
    cf.len = f->len;
    memcpy(cf.data, f->data, f->len);
    for (;;) {
        const ssize_t n = write(t->fd, &cf, sizeof cf);
        if (n == (ssize_t)sizeof cf) {
            t->stats.tx_frames++;
            return 0;
        }
        if (n >= 0) {
            return marv_can_fail(t, MARV_CAN_E_IO, "write on %s: %zd of %zu bytes", t->name, n,
                                 sizeof cf);
        }
        if (errno == EINTR) {
            continue;
        }
        if (errno == ENOBUFS || errno == EAGAIN) {
            const int err = errno;
            const int64_t now = marv_can_mono_ms();
            if (now >= deadline) {
                t->stats.tx_dropped++;
                return marv_can_fail(t, MARV_CAN_E_NOBUFS,
                                     "%s: transmit queue full for %d ms, frame 0x%03X dropped "
                                     "(%llu dropped so far)",
                                     t->name, t->send_timeout_ms, (unsigned)f->id,
                                     (unsigned long long)t->stats.tx_dropped);
            }
            t->stats.tx_retries++;
            if (err == EAGAIN) {
                /* socket send buffer full: POLLOUT tells when there is room */
                struct pollfd p;
                p.fd = t->fd;
                p.events = POLLOUT;
                p.revents = 0;
                (void)poll(&p, 1, (int)(deadline - now));
            } else {
                /* device queue full: POLLOUT does not reflect it, back off */
                const long left_us = (long)(deadline - now) * 1000L;
                marv_can_sleep_us(backoff_us < left_us ? backoff_us : left_us);
                if (backoff_us < 5000) {
                    backoff_us *= 2;
                }
            }
            continue;
        }
        return fail_errno(t, errno, "write");
    }
}

size_t marv_can_describe_error(uint32_t err_class, const uint8_t data[8], char *buf, size_t n)
{
    size_t len = 0u;
    int w;
#define ADD(...)                                                                                \
    do {                                                                                        \
        if (len < n) {                                                                          \
            w = snprintf(buf + len, n - len, __VA_ARGS__);                                      \
            if (w > 0) {                                                                        \
                len += (size_t)w < n - len ? (size_t)w : n - len - 1u;                          \
            }                                                                                   \
        }                                                                                       \
    } while (0)
    if (buf == NULL || n == 0u) {
        return 0u;
    }
    buf[0] = '\0';
    ADD("CAN error:");
    if (err_class & CAN_ERR_TX_TIMEOUT) {
        ADD(" tx-timeout");
    }
    if (err_class & CAN_ERR_LOSTARB) {
        ADD(" lost-arbitration(bit %u)", (unsigned)data[0]);
    }
    if (err_class & CAN_ERR_CRTL) {
        const uint8_t c = data[1];
        ADD(" controller(");
        if (c == 0u) {
            ADD("unspecified");
        }
        if (c & CAN_ERR_CRTL_RX_OVERFLOW) {
            ADD(" rx-overflow");
        }
        if (c & CAN_ERR_CRTL_TX_OVERFLOW) {
            ADD(" tx-overflow");
        }
        if (c & CAN_ERR_CRTL_RX_WARNING) {
            ADD(" rx-warning");
        }
        if (c & CAN_ERR_CRTL_TX_WARNING) {
            ADD(" tx-warning");
        }
        if (c & CAN_ERR_CRTL_RX_PASSIVE) {
            ADD(" rx-error-passive");
        }
        if (c & CAN_ERR_CRTL_TX_PASSIVE) {
            ADD(" tx-error-passive");
        }
        if (c & CAN_ERR_CRTL_ACTIVE) {
            ADD(" back-to-error-active");
        }
        ADD(" )");
    }
    if (err_class & CAN_ERR_PROT) {
        const uint8_t p = data[2];
        ADD(" protocol-violation(");
        if (p == 0u) {
            ADD("unspecified");
        }
        if (p & CAN_ERR_PROT_BIT) {
            ADD(" bit");
        }
        if (p & CAN_ERR_PROT_FORM) {
            ADD(" form");
        }
        if (p & CAN_ERR_PROT_STUFF) {
            ADD(" stuff");
        }
        if (p & CAN_ERR_PROT_BIT0) {
            ADD(" dominant-bit");
        }
        if (p & CAN_ERR_PROT_BIT1) {
            ADD(" recessive-bit");
        }
        if (p & CAN_ERR_PROT_OVERLOAD) {
            ADD(" overload");
        }
        if (p & CAN_ERR_PROT_ACTIVE) {
            ADD(" active-error");
        }
        if (p & CAN_ERR_PROT_TX) {
            ADD(" on-tx");
        }
        ADD(" at location 0x%02X)", (unsigned)data[3]);
    }
    if (err_class & CAN_ERR_TRX) {
        ADD(" transceiver(0x%02X)", (unsigned)data[4]);
    }
    if (err_class & CAN_ERR_ACK) {
        ADD(" no-ack (no other node on the bus?)");
    }
    if (err_class & CAN_ERR_BUSOFF) {
        ADD(" bus-off");
    }
    if (err_class & CAN_ERR_BUSERROR) {
        ADD(" bus-error");
    }
    if (err_class & CAN_ERR_RESTARTED) {
        ADD(" controller-restarted");
    }
    if (err_class & CAN_ERR_CNT) {
        ADD(" tx-errors=%u rx-errors=%u", (unsigned)data[6], (unsigned)data[7]);
    }
#undef ADD
    return len;
}

int marv_socketcan_recv(marv_can_transport *t, marv_can_msg *m, int64_t deadline_us)
{
    for (;;) {
        struct can_frame cf;
        struct iovec iov;
        struct msghdr msg;
        struct cmsghdr *c;
        char ctrl[CMSG_SPACE(sizeof(struct timeval)) + CMSG_SPACE(sizeof(uint32_t)) + 64];
        ssize_t n;
        int have_ts = 0;

        iov.iov_base = &cf;
        iov.iov_len = sizeof cf;
        memset(&msg, 0, sizeof msg);
        msg.msg_iov = &iov;
        msg.msg_iovlen = 1;
        msg.msg_control = ctrl;
        msg.msg_controllen = sizeof ctrl;
        n = recvmsg(t->fd, &msg, MSG_DONTWAIT);
        if (n < 0) {
            int w;
            if (errno == EINTR) {
                return 0;
            }
            if (errno != EAGAIN && errno != EWOULDBLOCK) {
                return fail_errno(t, errno, "recvmsg");
            }
            w = marv_can_wait_readable(t->fd, deadline_us);
            if (w < 0) {
                return fail_errno(t, errno, "poll");
            }
            if (w == 0) {
                return 0;
            }
            continue; /* readable, or POLLERR: recvmsg reports the error */
        }
        if (n != (ssize_t)sizeof cf || (msg.msg_flags & MSG_TRUNC) != 0) {
            t->stats.rx_malformed++;
            return marv_can_fail(t, MARV_CAN_E_IO,
                                 "%s: read %zd bytes, expected exactly %zu (struct can_frame)",
                                 t->name, n, sizeof cf);
        }
        memset(m, 0, sizeof *m);
        for (c = CMSG_FIRSTHDR(&msg); c != NULL; c = CMSG_NXTHDR(&msg, c)) {
            if (c->cmsg_level != SOL_SOCKET) {
                continue;
            }
            if (c->cmsg_type == SO_TIMESTAMP && c->cmsg_len >= CMSG_LEN(sizeof(struct timeval))) {
                struct timeval tv;
                memcpy(&tv, CMSG_DATA(c), sizeof tv);
                m->t_us = (int64_t)tv.tv_sec * 1000000 + (int64_t)tv.tv_usec;
                have_ts = 1;
            } else if (c->cmsg_type == SO_RXQ_OVFL && c->cmsg_len >= CMSG_LEN(sizeof(uint32_t))) {
                uint32_t drops;
                memcpy(&drops, CMSG_DATA(c), sizeof drops);
                t->stats.rx_kernel_dropped = drops;
            }
        }
        if (have_ts) {
            m->flags |= MARV_CAN_F_TS_KERNEL;
        } else {
            m->t_us = marv_can_now_us();
        }
        if (cf.len > 8u) {
            t->stats.rx_malformed++;
            return marv_can_fail(t, MARV_CAN_E_IO, "%s: received DLC %u > 8", t->name,
                                 (unsigned)cf.len);
        }
        m->frame.len = cf.len;
        memcpy(m->frame.data, cf.data, cf.len);
        if ((cf.can_id & CAN_ERR_FLAG) != 0u) {
            const uint32_t cls = cf.can_id & CAN_ERR_MASK;
            m->frame.id = cls;
            m->flags |= MARV_CAN_F_ERR;
            t->stats.rx_error_frames++;
            if (cls & CAN_ERR_BUSOFF) {
                t->bus_off = 1;
            }
            if (cls & CAN_ERR_RESTARTED) {
                t->bus_off = 0;
            }
            if (cls & CAN_ERR_CRTL) {
                const uint8_t s = cf.data[1];
                if (s & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) {
                    t->error_passive = 1;
                }
                if (s & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) {
                    t->error_warning = 1;
                }
                if (s & CAN_ERR_CRTL_ACTIVE) {
                    t->error_passive = 0;
                    t->error_warning = 0;
                }
            }
            {
                char text[200];
                marv_can_describe_error(cls, cf.data, text, sizeof text);
                (void)snprintf(t->status, sizeof t->status, "%.40s: %.200s", t->name, text);
            }
            return 2;
        }
        if (cf.can_id & CAN_EFF_FLAG) {
            m->flags |= MARV_CAN_F_EXT;
            m->frame.id = cf.can_id & CAN_EFF_MASK;
        } else {
            m->frame.id = cf.can_id & CAN_SFF_MASK;
        }
        if (cf.can_id & CAN_RTR_FLAG) {
            m->flags |= MARV_CAN_F_RTR;
        }
        t->stats.rx_frames++;
        return 1;
    }
}

void marv_socketcan_close(marv_can_transport *t)
{
    if (t->fd >= 0) {
        close(t->fd);
    }
    t->fd = -1;
}

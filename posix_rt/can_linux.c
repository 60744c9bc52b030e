/* can_linux - see can_linux.h. Linux only: the OS headers live here and nowhere else. */
#define _GNU_SOURCE
#include "can_linux.h"

#include <errno.h>
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <time.h>
#include <unistd.h>

#define MAX_FILTERS 16

int can_linux_open(can_linux_t *c, const char *ifname, const can_linux_filter_t *filters,
                   size_t n_filters, int rcvbuf_bytes, uint32_t flags)
{
    c->fd = -1;
    c->rcvbuf_bytes = 0;
    c->rxq_drops = 0;
    if (ifname == NULL || strlen(ifname) >= IFNAMSIZ || n_filters > MAX_FILTERS) {
        return -EINVAL;
    }
    const int fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (fd < 0) {
        return -errno;
    }
    int rc = 0;
    struct ifreq ifr;
    memset(&ifr, 0, sizeof ifr);
    strncpy(ifr.ifr_name, ifname, IFNAMSIZ - 1);
    if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
        rc = -errno;
        goto fail;
    }
    const int ifindex = ifr.ifr_ifindex;
    if (ioctl(fd, SIOCGIFFLAGS, &ifr) < 0) {
        rc = -errno;
        goto fail;
    }
    if ((ifr.ifr_flags & IFF_UP) == 0) {
        rc = -ENETDOWN;
        goto fail;
    }
    struct can_filter kf[MAX_FILTERS];
    for (size_t i = 0; i < n_filters; ++i) {
        kf[i].can_id = filters[i].id & CAN_SFF_MASK;
        kf[i].can_mask = (filters[i].mask & CAN_SFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG;
    }
    if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, kf, (socklen_t)(n_filters * sizeof kf[0])) <
        0) {
        rc = -errno;
        goto fail;
    }
    const can_err_mask_t err_mask = CAN_ERR_BUSOFF | CAN_ERR_CRTL | CAN_ERR_RESTARTED |
                                    CAN_ERR_TX_TIMEOUT | CAN_ERR_ACK | CAN_ERR_BUSERROR;
    if ((flags & CAN_LINUX_ERROR_FRAMES) != 0u &&
        setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0) {
        rc = -errno;
        goto fail;
    }
    const int one = 1;
    if (setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) < 0 ||
        setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) < 0) {
        rc = -errno;
        goto fail;
    }
    if (rcvbuf_bytes > 0 &&
        setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &rcvbuf_bytes, sizeof rcvbuf_bytes) < 0 &&
        setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf_bytes, sizeof rcvbuf_bytes) < 0) {
        rc = -errno;
        goto fail;
    }
    int got = 0;
    socklen_t len = sizeof got;
    if (getsockopt(fd, SOL_SOCKET, SO_RCVBUF, &got, &len) == 0) {
        c->rcvbuf_bytes = got;
    }
    struct sockaddr_can addr;
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifindex;
    if (bind(fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
        rc = -errno;
        goto fail;
    }
    c->fd = fd;
    return 0;
fail:
    close(fd);
    return rc;
}

int can_linux_send(can_linux_t *c, uint32_t id, const uint8_t *data, uint8_t dlc)
{
    if (dlc > 8u) {
        return -EINVAL;
    }
    struct can_frame fr;
    memset(&fr, 0, sizeof fr);
    fr.can_id = id & CAN_SFF_MASK;
    if (id & CAN_LINUX_EFF) {
        fr.can_id = (id & CAN_EFF_MASK) | CAN_EFF_FLAG;
    }
    fr.can_dlc = dlc;
    memcpy(fr.data, data, dlc);
    const ssize_t n = send(c->fd, &fr, sizeof fr, MSG_DONTWAIT);
    if (n < 0) {
        return -errno;
    }
    return n == (ssize_t)sizeof fr ? 0 : -EIO;
}

int can_linux_recv(can_linux_t *c, can_linux_frame_t *f)
{
    struct can_frame fr;
    char ctrl[CMSG_SPACE(sizeof(uint32_t)) + CMSG_SPACE(sizeof(struct timespec))];
    struct iovec iov = {.iov_base = &fr, .iov_len = sizeof fr};
    struct msghdr msg;
    memset(&msg, 0, sizeof msg);
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = ctrl;
    msg.msg_controllen = sizeof ctrl;
    const ssize_t n = recvmsg(c->fd, &msg, MSG_DONTWAIT);
    if (n < 0) {
        return (errno == EAGAIN || errno == EWOULDBLOCK) ? 0 : -errno;
    }
    int64_t rx_wall_ns = 0;
    for (struct cmsghdr *cm = CMSG_FIRSTHDR(&msg); cm != NULL; cm = CMSG_NXTHDR(&msg, cm)) {
        if (cm->cmsg_level == SOL_SOCKET && cm->cmsg_type == SO_RXQ_OVFL) {
            uint32_t drops;
            memcpy(&drops, CMSG_DATA(cm), sizeof drops);
            c->rxq_drops = drops;
        } else if (cm->cmsg_level == SOL_SOCKET && cm->cmsg_type == SCM_TIMESTAMPNS) {
            struct timespec ts;
            memcpy(&ts, CMSG_DATA(cm), sizeof ts);
            rx_wall_ns = (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
        }
    }
    if (n != (ssize_t)sizeof fr) {
        return -EIO;
    }
    memset(f, 0, sizeof *f);
    f->rx_wall_ns = rx_wall_ns;
    f->error = (fr.can_id & CAN_ERR_FLAG) != 0u;
    if (f->error) {
        f->err_bits = fr.can_id & CAN_ERR_MASK;
        f->bus_off = (fr.can_id & CAN_ERR_BUSOFF) != 0u;
        return 1;
    }
    if (fr.can_id & CAN_EFF_FLAG) {
        f->id = (fr.can_id & CAN_EFF_MASK) | CAN_LINUX_EFF;
    } else {
        f->id = fr.can_id & CAN_SFF_MASK;
    }
    if (fr.can_id & CAN_RTR_FLAG) {
        f->id |= CAN_LINUX_RTR;
    }
    f->dlc = fr.can_dlc > 8u ? 8u : fr.can_dlc;
    memcpy(f->data, fr.data, f->dlc);
    return 1;
}

static int wait_for(int fd, short events, int64_t timeout_us)
{
    struct pollfd p = {.fd = fd, .events = events};
    const struct timespec ts = {.tv_sec = (time_t)(timeout_us / 1000000),
                                .tv_nsec = (long)(timeout_us % 1000000) * 1000L};
    const int n = ppoll(&p, 1, timeout_us < 0 ? NULL : &ts, NULL);
    if (n < 0) {
        return -errno;
    }
    if (n > 0 && (p.revents & POLLERR)) {
        /* The kernel's reason (interface down / unregistered), as recv would report it. */
        int err = 0;
        socklen_t len = sizeof err;
        if (getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) == 0 && err > 0) {
            return -err;
        }
        return -EIO;
    }
    if (n > 0 && (p.revents & POLLNVAL)) {
        return -EIO;
    }
    return n > 0 ? 1 : 0;
}

int can_linux_wait(can_linux_t *c, int64_t timeout_us)
{
    return wait_for(c->fd, POLLIN, timeout_us);
}

int can_linux_wait_tx(can_linux_t *c, int64_t timeout_us)
{
    return wait_for(c->fd, POLLOUT, timeout_us);
}

void can_linux_close(can_linux_t *c)
{
    if (c->fd >= 0) {
        close(c->fd);
        c->fd = -1;
    }
}

/* can_linux - SocketCAN adapter of the HIL plant node. Contract in can_linux.h. */
#define _GNU_SOURCE
#include "can_linux.h"

#include <errno.h>
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#ifndef SO_RXQ_OVFL
#define SO_RXQ_OVFL 40
#endif

enum { MAX_FILTERS = 16 };

int can_linux_open(can_linux_t *c, const char *iface, const uint32_t *ids, size_t n,
                   int rcvbuf_bytes)
{
    memset(c, 0, sizeof *c);
    c->fd = -1;
    if (n > MAX_FILTERS || strlen(iface) >= IFNAMSIZ) {
        return -EINVAL;
    }
    int fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (fd < 0) {
        return -errno;
    }
    struct can_filter filters[MAX_FILTERS];
    for (size_t i = 0; i < n; i++) {
        filters[i].can_id = ids[i];
        filters[i].can_mask = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
    }
    int one = 1;
    int err = 0;
    if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters, (socklen_t)(n * sizeof filters[0])) <
            0 ||
        setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) < 0) {
        err = -errno;
        goto fail;
    }
    if (setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &rcvbuf_bytes, sizeof rcvbuf_bytes) < 0) {
        (void)setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf_bytes, sizeof rcvbuf_bytes);
    }
    socklen_t len = sizeof c->rcvbuf_bytes;
    (void)getsockopt(fd, SOL_SOCKET, SO_RCVBUF, &c->rcvbuf_bytes, &len);
    struct ifreq ifr;
    memset(&ifr, 0, sizeof ifr);
    strncpy(ifr.ifr_name, iface, IFNAMSIZ - 1);
    if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
        err = -errno;
        goto fail;
    }
    struct sockaddr_can addr;
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
        err = -errno;
        goto fail;
    }
    int flags = fcntl(fd, F_GETFL, 0);
    if (flags < 0 || fcntl(fd, F_SETFL, flags | O_NONBLOCK) < 0) {
        err = -errno;
        goto fail;
    }
    c->fd = fd;
    return 0;
fail:
    close(fd);
    return err;
}

void can_linux_close(can_linux_t *c)
{
    if (c->fd >= 0) {
        close(c->fd);
        c->fd = -1;
    }
}

int can_linux_send(can_linux_t *c, uint32_t id, const uint8_t *data, uint8_t dlc)
{
    struct can_frame f;
    memset(&f, 0, sizeof f);
    f.can_id = id & CAN_SFF_MASK;
    f.can_dlc = dlc > 8u ? 8u : dlc;
    memcpy(f.data, data, f.can_dlc);
    for (int attempt = 0; attempt < 10; attempt++) {
        ssize_t w = write(c->fd, &f, sizeof f);
        if (w == (ssize_t)sizeof f) {
            return 0;
        }
        if (w < 0 && (errno == ENOBUFS || errno == EAGAIN)) {
            struct pollfd p = {.fd = c->fd, .events = POLLOUT, .revents = 0};
            (void)poll(&p, 1, 1);
            continue;
        }
        if (w < 0 && errno == EINTR) {
            continue;
        }
        c->tx_errors++;
        return w < 0 ? -errno : -EIO;
    }
    c->tx_errors++;
    return -ENOBUFS;
}

int can_linux_recv(can_linux_t *c, uint32_t *id, uint8_t data[8], uint8_t *dlc)
{
    struct can_frame f;
    char ctrl[CMSG_SPACE(sizeof(uint32_t))];
    struct iovec iov = {.iov_base = &f, .iov_len = sizeof f};
    struct msghdr msg;
    memset(&msg, 0, sizeof msg);
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = ctrl;
    msg.msg_controllen = sizeof ctrl;
    ssize_t r = recvmsg(c->fd, &msg, MSG_DONTWAIT);
    if (r < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) {
            return 0;
        }
        return -errno;
    }
    for (struct cmsghdr *cm = CMSG_FIRSTHDR(&msg); cm != NULL; cm = CMSG_NXTHDR(&msg, cm)) {
        if (cm->cmsg_level == SOL_SOCKET && cm->cmsg_type == SO_RXQ_OVFL) {
            memcpy(&c->rxq_drops, CMSG_DATA(cm), sizeof c->rxq_drops);
        }
    }
    if (r < (ssize_t)sizeof f) {
        c->rx_short_reads++;
        return 0;
    }
    *id = f.can_id;
    *dlc = f.can_dlc;
    memset(data, 0, 8);
    memcpy(data, f.data, f.can_dlc > 8u ? 8u : f.can_dlc);
    return 1;
}

int can_linux_wait(can_linux_t *c, int64_t timeout_us)
{
    struct pollfd p = {.fd = c->fd, .events = POLLIN, .revents = 0};
    struct timespec ts;
    if (timeout_us < 0) {
        timeout_us = 0;
    }
    ts.tv_sec = (time_t)(timeout_us / 1000000);
    ts.tv_nsec = (long)(timeout_us % 1000000) * 1000L;
    int r = ppoll(&p, 1, &ts, NULL);
    if (r < 0) {
        return errno == EINTR ? 0 : -errno;
    }
    if (r > 0 && (p.revents & (POLLERR | POLLHUP | POLLNVAL)) != 0 && (p.revents & POLLIN) == 0) {
        return -ENETDOWN;
    }
    return r > 0 ? 1 : 0;
}

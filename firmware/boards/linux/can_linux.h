/*
 * can_linux - the Linux SocketCAN adapter of rig_ctrl: the only file that touches sockets.
 * Every fallible call returns 0 (or a count) on success and -errno on failure, so the board
 * logic never reads errno. Classic CAN, raw socket, non-blocking.
 */
#ifndef CAN_LINUX_H
#define CAN_LINUX_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct {
    uint32_t id;   /**< 11-bit ID, or 29-bit with CAN_LINUX_EFF */
    uint32_t mask; /**< kernel filter mask (CAN_SFF_MASK for an exact standard ID) */
} can_linux_filter_t;

#define CAN_LINUX_EFF 0x80000000u /**< id flag: extended frame */
#define CAN_LINUX_RTR 0x40000000u /**< id flag: remote frame */

typedef struct {
    uint32_t id; /**< ID with CAN_LINUX_EFF / CAN_LINUX_RTR flags */
    uint8_t dlc; /**< 0..8 */
    uint8_t data[8];
    bool error;        /**< an error frame (controller/bus state), not data */
    bool bus_off;      /**< error frame says bus-off */
    uint32_t err_bits; /**< error class bits (linux/can/error.h CAN_ERR_*) */
} can_linux_frame_t;

typedef struct {
    int fd;
    int rcvbuf_bytes;   /**< receive buffer the kernel granted [bytes] */
    uint32_t rxq_drops; /**< SO_RXQ_OVFL: frames the kernel dropped for this socket (grows) */
} can_linux_t;

/**
 * Open a raw CAN socket on ifname with the given kernel filters and an SO_RCVBUF of
 * rcvbuf_bytes (SO_RCVBUFFORCE first, then SO_RCVBUF capped by rmem_max), enable SO_RXQ_OVFL
 * and error frames (bus-off, controller problems), make it non-blocking.
 * @retval 0 ok  @retval -EAFNOSUPPORT kernel without SocketCAN  @retval -ENODEV no such
 * interface  @retval -ENETDOWN interface down (checked with SIOCGIFFLAGS)  @retval other -errno
 */
int can_linux_open(can_linux_t *c, const char *ifname, const can_linux_filter_t *filters,
                   size_t n_filters, int rcvbuf_bytes);

/** Queue one frame; never blocks. @retval 0 @retval -EAGAIN/-ENOBUFS tx queue full
 * @retval -ENETDOWN @retval other -errno */
int can_linux_send(can_linux_t *c, uint32_t id, const uint8_t *data, uint8_t dlc);

/** Read one frame if any. @retval 1 frame in *f @retval 0 none pending @retval -errno.
 * Updates rxq_drops from the SO_RXQ_OVFL ancillary data. */
int can_linux_recv(can_linux_t *c, can_linux_frame_t *f);

/** Wait until a frame is readable. @retval 1 readable @retval 0 timeout @retval -EINTR
 * (signal) @retval other -errno */
int can_linux_wait(can_linux_t *c, int timeout_ms);

/** Wait until the socket can send again (after -EAGAIN/-ENOBUFS). Same return values. */
int can_linux_wait_tx(can_linux_t *c, int timeout_ms);

void can_linux_close(can_linux_t *c);

#endif /* CAN_LINUX_H */

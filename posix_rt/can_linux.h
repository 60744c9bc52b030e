/*
 * can_linux - the Linux SocketCAN adapter (posix_rt): the only file that touches CAN sockets.
 * Used by the rig_ctrl board (firmware/boards/linux/) and the HIL plant node (hil_plant/node/).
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

/** can_linux_open flag: deliver error frames (bus-off, controller problems, restarts). */
#define CAN_LINUX_ERROR_FRAMES 0x1u

typedef struct {
    uint32_t id; /**< ID with CAN_LINUX_EFF / CAN_LINUX_RTR flags */
    uint8_t dlc; /**< 0..8 */
    uint8_t data[8];
    bool error;         /**< an error frame (controller/bus state), not data */
    bool bus_off;       /**< error frame says bus-off */
    uint32_t err_bits;  /**< error class bits (linux/can/error.h CAN_ERR_*) */
    int64_t rx_wall_ns; /**< [ns] CLOCK_REALTIME when the kernel queued the frame for this
                             socket (SO_TIMESTAMPNS, as candump's stamps); 0 = not given */
} can_linux_frame_t;

typedef struct {
    int fd;
    int rcvbuf_bytes;   /**< receive buffer the kernel granted [bytes] */
    uint32_t rxq_drops; /**< SO_RXQ_OVFL: frames the kernel dropped for this socket (grows) */
} can_linux_t;

/**
 * Open a raw CAN socket on ifname with the given kernel filters (at most 16; none = receive
 * nothing) and an SO_RCVBUF of rcvbuf_bytes (SO_RCVBUFFORCE first, then SO_RCVBUF capped by
 * rmem_max; 0 = the kernel's default), enable SO_RXQ_OVFL, with CAN_LINUX_ERROR_FRAMES in
 * flags also error frames (bus-off, controller problems), enable SO_TIMESTAMPNS (each
 * frame's kernel receive time), make it non-blocking.
 * c->rcvbuf_bytes is what the kernel granted: compare it with what was asked.
 * @retval 0 ok  @retval -EINVAL bad name or too many filters  @retval -EAFNOSUPPORT kernel
 * without SocketCAN  @retval -ENODEV no such interface  @retval -ENETDOWN interface down
 * (checked with SIOCGIFFLAGS)  @retval other -errno
 */
int can_linux_open(can_linux_t *c, const char *ifname, const can_linux_filter_t *filters,
                   size_t n_filters, int rcvbuf_bytes, uint32_t flags);

/** Queue one frame; never blocks. @retval 0 @retval -EAGAIN/-ENOBUFS tx queue full
 * @retval -ENETDOWN @retval other -errno */
int can_linux_send(can_linux_t *c, uint32_t id, const uint8_t *data, uint8_t dlc);

/** Read one frame if any. @retval 1 frame in *f @retval 0 none pending @retval -EINTR
 * (signal) @retval -EIO a read shorter than a CAN frame @retval other -errno (-ENETDOWN:
 * the interface went down). Updates rxq_drops from the SO_RXQ_OVFL ancillary data. */
int can_linux_recv(can_linux_t *c, can_linux_frame_t *f);

/** Wait until a frame is readable or timeout_us [us] passed (< 0: no limit).
 * @retval 1 readable @retval 0 timeout @retval -EINTR (signal) @retval -ENETDOWN / -ENODEV
 * the interface went down / away (the socket's pending error) @retval other -errno */
int can_linux_wait(can_linux_t *c, int64_t timeout_us);

/** Wait until the socket can send again (after -EAGAIN/-ENOBUFS). Same return values. */
int can_linux_wait_tx(can_linux_t *c, int64_t timeout_us);

void can_linux_close(can_linux_t *c);

#endif /* CAN_LINUX_H */

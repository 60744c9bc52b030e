/*
 * can_linux - the HIL plant node's only SocketCAN code: a raw CAN socket with kernel
 * filters, a sized receive buffer and the kernel's drop counter (SO_RXQ_OVFL).
 * Every fallible call returns 0 (or a count) or -errno.
 */
#ifndef HIL_NODE_CAN_LINUX_H
#define HIL_NODE_CAN_LINUX_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    int fd;
    int rcvbuf_bytes;        /* receive buffer the kernel granted [bytes] */
    uint32_t rxq_drops;      /* kernel's drop count for this socket, last seen (grows) */
    uint64_t tx_errors;      /* frames that could not be sent (counted, not retried forever) */
    uint64_t rx_short_reads; /* reads that returned less than a CAN frame */
} can_linux_t;

/*
 * Open a raw CAN socket on iface, receive only the n IDs in ids (exact 11-bit match), ask for
 * rcvbuf_bytes of receive buffer (SO_RCVBUFFORCE, then SO_RCVBUF), enable SO_RXQ_OVFL and
 * make it non-blocking. @retval 0 or -errno (-ENODEV: no such interface).
 */
int can_linux_open(can_linux_t *c, const char *iface, const uint32_t *ids, size_t n,
                   int rcvbuf_bytes);

void can_linux_close(can_linux_t *c);

/* Send one frame (blocking for at most ~1 ms on a full queue). @retval 0 or -errno. */
int can_linux_send(can_linux_t *c, uint32_t id, const uint8_t *data, uint8_t dlc);

/*
 * Read one frame if one is waiting. @retval 1 frame read (id, data[8], *dlc set),
 * 0 nothing waiting, -errno on error. Updates c->rxq_drops from the ancillary data.
 */
int can_linux_recv(can_linux_t *c, uint32_t *id, uint8_t data[8], uint8_t *dlc);

/* Wait until a frame is readable or timeout_us passed. @retval 1 readable, 0 timeout, -errno. */
int can_linux_wait(can_linux_t *c, int64_t timeout_us);

#endif /* HIL_NODE_CAN_LINUX_H */

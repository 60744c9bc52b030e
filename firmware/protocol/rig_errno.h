/*
 * rig_errno - the project's one error scheme for C: a fallible function returns 0 (or a
 * documented non-negative result) or a negative errno value. The values are the Linux errno
 * numbers, written out here so that portable code (firmware core, protocol, the plant node's
 * logic; bare-metal and freestanding builds) needs no <errno.h>; Linux code may compare them
 * with -EINVAL etc. directly (firmware/boards/linux/rig_ctrl.c checks that they agree). The plant
 * library's PLANT_E* codes (hil_plant/plant.h) are the same numbers.
 *
 * A reason that must travel on the bus (the schedule's TSCHED_E_* in CTRL_TELEM_SCHED) is a
 * separate field (last_error), never the return value.
 */
#ifndef RIG_ERRNO_H
#define RIG_ERRNO_H

#define RIG_ENOENT     2   /**< no such entry: unknown CAN ID, no table installed */
#define RIG_EIO        5   /**< I/O error */
#define RIG_E2BIG      7   /**< too many items */
#define RIG_EAGAIN     11  /**< not yet: a command for a tick that has not come */
#define RIG_EINVAL     22  /**< bad argument, calibration or configuration */
#define RIG_EDOM       33  /**< value not finite */
#define RIG_ERANGE     34  /**< value outside its range (DBC range, table limits) */
#define RIG_ENODATA    61  /**< incomplete: not every part arrived */
#define RIG_EPROTO     71  /**< protocol sequence broken (transfer out of order) */
#define RIG_EBADMSG    74  /**< message corrupt: CRC mismatch, undecodable frame */
#define RIG_EMSGSIZE   90  /**< wrong frame length (DLC) */
#define RIG_EOPNOTSUPP 95  /**< unknown operation */
#define RIG_EALREADY   114 /**< repeated: alive counter seen already */
#define RIG_ESTALE     116 /**< too old: a command for a tick in the past */

#endif /* RIG_ERRNO_H */

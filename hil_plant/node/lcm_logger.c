/*
 * hil_lcm_logger - an LCM logger for the HIL rig that loses nothing silently.
 *
 * lcm-logger of the LCM distribution subscribes with the library's default queue of 30
 * messages: when its loop is held up for more than 30 messages (1 kHz PLANT_TRUTH in a slow
 * VM), the library drops the rest and nothing says so. This logger writes the same log
 * format (lcm_eventlog, readable by lcm-logplayer, lcm-spy, lcm.EventLog), subscribes with a
 * queue of HIL_LOG_QUEUE messages, and reports at exit: events and bytes per run, the
 * largest queue backlog seen, write errors, and the kernel's UDP drop counter of its own
 * socket (and, for information, of the other sockets bound to the LCM port) from
 * /proc/net/udp, so a loss anywhere on the path is visible.
 *
 *   hil_lcm_logger [--lcm-url URL] [--lcm-channel REGEX] [--stats FILE] LOGFILE
 *
 * (--lcm-channel is an LCM channel regular expression, lcm-logger's --channel; in every
 * program of the rig -c/--channel is the CAN channel, so this logger refuses --channel.)
 *
 * Stops on SIGINT/SIGTERM after writing what is queued. Exit status (README.md) 0, 2 on bad
 * arguments or setup, 3 on a write error or lost messages.
 */
#define _GNU_SOURCE
#include <dirent.h>
#include <errno.h>
#include <getopt.h>
#include <lcm/lcm.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli_args.h"
#include <unistd.h>

#include "stop_signal.h"

#define HIL_LOG_QUEUE 200000 /* [messages] subscription queue (~100 MB of 500 B messages) */

typedef struct {
    lcm_eventlog_t *log;
    lcm_subscription_t *sub;
    int64_t events;
    int64_t bytes;
    int64_t write_errors;
    int max_backlog;
} logger_t;

static void on_message(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    logger_t *lg = user;
    lcm_eventlog_event_t ev;
    memset(&ev, 0, sizeof ev);
    ev.eventnum = lg->events;
    ev.timestamp = rbuf->recv_utime;
    ev.channellen = (int32_t)strlen(channel);
    ev.datalen = (int32_t)rbuf->data_size;
    ev.channel = (char *)channel;
    ev.data = rbuf->data;
    if (lcm_eventlog_write_event(lg->log, &ev) != 0) {
        lg->write_errors++;
        return;
    }
    lg->events++;
    lg->bytes += rbuf->data_size;
    int backlog = lcm_subscription_get_queue_size(lg->sub);
    if (backlog > lg->max_backlog) {
        lg->max_backlog = backlog;
    }
}

/* Port of a udpm URL ("udpm://239.255.76.67:7667?..."), 7667 if none is given. */
static unsigned url_port(const char *url)
{
    unsigned port = 7667;
    if (url != NULL) {
        const char *p = strstr(url, "://");
        p = p != NULL ? strchr(p + 3, ':') : NULL;
        if (p != NULL) {
            port = (unsigned)strtoul(p + 1, NULL, 10);
        }
    }
    return port;
}

/* Is inode one of this process's sockets? */
static bool own_socket(unsigned long inode)
{
    char want[64];
    snprintf(want, sizeof want, "socket:[%lu]", inode);
    DIR *d = opendir("/proc/self/fd");
    if (d == NULL) {
        return false;
    }
    bool found = false;
    struct dirent *e;
    while (!found && (e = readdir(d)) != NULL) {
        char link[300];
        char target[64];
        snprintf(link, sizeof link, "/proc/self/fd/%s", e->d_name);
        ssize_t n = readlink(link, target, sizeof target - 1);
        if (n > 0) {
            target[n] = '\0';
            found = strcmp(target, want) == 0;
        }
    }
    closedir(d);
    return found;
}

/* Drop counters of the UDP sockets bound to port, from /proc/net/udp: this process's own
 * (*own) and every other receiver's on the machine (*others). Returns -1 if unreadable. */
static int udp_drops(unsigned port, long long *own, long long *others)
{
    *own = 0;
    *others = 0;
    FILE *f = fopen("/proc/net/udp", "r");
    if (f == NULL) {
        return -1;
    }
    char line[512];
    if (fgets(line, sizeof line, f) == NULL) { /* header */
        fclose(f);
        return -1;
    }
    while (fgets(line, sizeof line, f) != NULL) {
        /* sl local rem st tx:rx tr:when retrnsmt uid timeout inode ref pointer drops */
        char local[64];
        unsigned long inode = 0;
        long long drops = 0;
        int n = sscanf(line, " %*s %63s %*s %*s %*s %*s %*s %*s %*s %lu %*s %*s %lld", local,
                       &inode, &drops);
        const char *colon = strchr(local, ':');
        if (n != 3 || colon == NULL || strtoul(colon + 1, NULL, 16) != port) {
            continue;
        }
        if (own_socket(inode)) {
            *own += drops;
        } else {
            *others += drops;
        }
    }
    fclose(f);
    return 0;
}

static int64_t mono_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

typedef struct {
    const char *url;
    const char *regex;
    const char *stats_path;
} args_t;

static int parse_option(int opt, const char *v, void *user)
{
    args_t *a = user;
    switch (opt) {
    case 'u':
        a->url = v;
        break;
    case 'r':
        a->regex = v;
        break;
    case 's':
        a->stats_path = v;
        break;
    default:
        return RIG_EXIT_USAGE;
    }
    return 0;
}

int main(int argc, char **argv)
{
    static const struct option long_options[] = {
        {"lcm-url", required_argument, NULL, 'u'},
        {"lcm-channel", required_argument, NULL, 'r'},
        {"stats", required_argument, NULL, 's'},
        {"help", no_argument, NULL, 'h'},
        {"channel", optional_argument, NULL, CLI_OPT_RENAMED},
        {NULL, 0, NULL, 0},
    };
    static const cli_renamed_t renamed[] = {{"channel", "lcm-channel"}};
    static const char *const usage[] = {
        "usage: hil_lcm_logger [--lcm-url URL] [--lcm-channel REGEX] [--stats FILE] LOGFILE\n",
        NULL};
    static const cli_options_t options = {.prog = "hil_lcm_logger",
                                          .optstring = ":h",
                                          .longopts = long_options,
                                          .usage = usage,
                                          .renamed = renamed,
                                          .n_renamed = 1,
                                          .parse = parse_option,
                                          .positional = true};
    args_t a = {.url = getenv("LCM_DEFAULT_URL"), .regex = ".*"};
    const int parsed = cli_parse_options(&options, argc, argv, &a);
    if (parsed != 0) {
        return parsed;
    }
    const char *url = a.url;
    const char *regex = a.regex;
    const char *stats_path = a.stats_path;
    if (optind != argc - 1) {
        fprintf(stderr, "hil_lcm_logger: give exactly one LOGFILE (--help)\n");
        return RIG_EXIT_USAGE;
    }
    const char *path = argv[optind];
    static logger_t lg;
    lg.log = lcm_eventlog_create(path, "w");
    if (lg.log == NULL) {
        fprintf(stderr, "hil_lcm_logger: cannot create %s: %s\n", path, strerror(errno));
        return RIG_EXIT_USAGE;
    }
    lcm_t *lcm = lcm_create(url);
    if (lcm == NULL) {
        fprintf(stderr, "hil_lcm_logger: cannot create LCM for %s\n", url ? url : "default");
        lcm_eventlog_destroy(lg.log);
        return RIG_EXIT_USAGE;
    }
    lg.sub = lcm_subscribe(lcm, regex, on_message, &lg);
    if (lg.sub == NULL || lcm_subscription_set_queue_capacity(lg.sub, HIL_LOG_QUEUE) != 0) {
        fprintf(stderr, "hil_lcm_logger: cannot subscribe to '%s'\n", regex);
        lcm_destroy(lcm);
        lcm_eventlog_destroy(lg.log);
        return RIG_EXIT_USAGE;
    }
    stop_signal_install();
    const unsigned port = url_port(url);
    int64_t next_flush = mono_ms() + 200;
    while (!stop_signal_requested()) {
        int rc = lcm_handle_timeout(lcm, 100);
        if (rc < 0 && !stop_signal_requested()) {
            fprintf(stderr, "hil_lcm_logger: lcm_handle failed\n");
            break;
        }
        if (mono_ms() >= next_flush) {
            fflush(lg.log->f);
            next_flush = mono_ms() + 200;
        }
    }
    /* what the library has queued already */
    while (lcm_subscription_get_queue_size(lg.sub) > 0 && lcm_handle_timeout(lcm, 0) > 0) {
    }
    long long own_drops = -1;
    long long other_drops = -1;
    if (udp_drops(port, &own_drops, &other_drops) != 0) {
        own_drops = other_drops = -1;
    }
    lcm_destroy(lcm);
    lcm_eventlog_destroy(lg.log);
    char json[512];
    snprintf(json, sizeof json,
             "{\"events\": %lld, \"bytes\": %lld, \"write_errors\": %lld, \"max_backlog\": %d, "
             "\"queue_capacity\": %d, \"udp_port\": %u, \"udp_drops\": %lld, "
             "\"udp_drops_other_sockets\": %lld}\n",
             (long long)lg.events, (long long)lg.bytes, (long long)lg.write_errors, lg.max_backlog,
             HIL_LOG_QUEUE, port, own_drops, other_drops);
    fprintf(stderr, "hil_lcm_logger: %s", json);
    if (stats_path != NULL) {
        FILE *f = fopen(stats_path, "w");
        if (f == NULL || fputs(json, f) < 0) {
            fprintf(stderr, "hil_lcm_logger: cannot write %s\n", stats_path);
        }
        if (f != NULL) {
            fclose(f);
        }
    }
    /* 3 = RIG_EXIT_RUNTIME (cli/cli_args.h) */
    return (lg.write_errors > 0 || own_drops != 0 || lg.max_backlog >= HIL_LOG_QUEUE)
               ? RIG_EXIT_RUNTIME
               : RIG_EXIT_OK;
}

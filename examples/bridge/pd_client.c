/*
 * pd_client.c: a PD knee controller in C that closes its loop on the hurex-mj twin over
 * the UDP bridge (`hurex-mj serve SCENARIO`). One file, C99, the standard library and
 * POSIX sockets only.
 *
 *   cc -std=c99 -O2 -Wall -Wextra -o pd_client examples/bridge/pd_client.c -lm
 *   hurex-mj serve nominal_sine &          # prints: hurex-mj serve: listening on HOST:PORT
 *   ./pd_client 127.0.0.1 47800 [kp kd]
 *
 * Session: HELLO (a random nonce, sent again every HELLO_EVERY_S until answered) -> WELCOME
 * (the nonce echoed, the session token); then
 * per tick MEASUREMENT (seq) -> COMMAND (the same seq, the token); END closes the session.
 * The law, on the measured knee and the reference the server sends:
 *
 *   e = ref_angle - knee,  de = ref_velocity - knee_velocity          (rad, rad/s)
 *   duty_flexor = clamp(kp e + kd de, -1, 1),  duty_extensor = -duty_flexor
 *
 * (filling the flexor and exhausting the extensor flexes the knee). A duty sets a valve's
 * flow, so the kd term's ref_velocity part is the law's velocity feed-forward.
 * A MEASUREMENT the server sends again (its COMMAND was overdue) gets the same COMMAND
 * again and is one tick; sequence numbers may jump (a tick the plant skips asking).
 * At the end it prints one line: "pd_client: N ticks, RMSE X deg", N the MEASUREMENTs
 * answered and X the root mean square of (ref_angle - knee) over them, in degrees.
 * Exit status: 0 after an END "done"; 1 on any other END, a server silent for
 * TIMEOUT_S, a REJECT or a socket error; 2 on bad arguments.
 *
 * The wire format: every multi-byte field is little-endian, at a fixed byte offset. The
 * offsets below are those of the tables in docs/bridge.md (generated from
 * hurex_mj/bridge/wire.py, the only place a field is declared); tests/bridge/test_c_client.py
 * checks that every #define OFF_, SIZE_ and KIND_ here equals wire.py's, so this file cannot
 * go stale silently. Fields are assembled byte by byte, so the host's byte order does not
 * matter; a float64 is moved bit for bit through a uint64_t, which needs IEEE 754 doubles
 * stored in the integers' byte order (checked at start).
 */
#define _POSIX_C_SOURCE 200112L

#include <errno.h>
#include <math.h>
#include <netdb.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <sys/types.h>
#include <time.h>
#include <unistd.h>

/* ---- wire format (docs/bridge.md, "Wire format"; hurex_mj/bridge/wire.py) ---- */
#define WIRE_VERSION 1
#define KIND_HELLO 1
#define KIND_WELCOME 2
#define KIND_MEASUREMENT 3
#define KIND_COMMAND 4
#define KIND_END 5
#define KIND_REJECT 6

/* the 16-byte header every datagram starts with */
#define OFF_HEADER_MAGIC 0   /* 4 bytes "HXMJ" */
#define OFF_HEADER_VERSION 4 /* uint16 */
#define OFF_HEADER_KIND 6    /* uint8 */
#define OFF_HEADER_FLAGS 7   /* uint8, 0 */
#define OFF_HEADER_TOKEN 8   /* uint64, the session token (0 in HELLO) */

#define SIZE_HELLO 24
#define OFF_HELLO_NONCE 16 /* uint64 */

#define SIZE_WELCOME 88
#define OFF_WELCOME_NONCE 16       /* uint64, HELLO's nonce */
#define OFF_WELCOME_SAMPLE_TIME 24 /* float64, s */
#define OFF_WELCOME_N_TICKS 32     /* uint32 */
#define OFF_WELCOME_CLOCK 36       /* uint8, 0 lockstep, 1 real time */
#define OFF_WELCOME_DEADLINE 40    /* float64, s */
#define OFF_WELCOME_SCENARIO 56    /* 32 bytes, UTF-8, NUL-padded */
#define SCENARIO_BYTES 32

#define SIZE_REJECT 32
#define OFF_REJECT_NONCE 16          /* uint64 */
#define OFF_REJECT_SERVER_VERSION 24 /* uint16 */
#define OFF_REJECT_REASON 26         /* uint8, 0 wrong version, 1 busy */

#define SIZE_MEASUREMENT 160
#define OFF_MEASUREMENT_SEQ 16           /* uint32, the tick's index */
#define OFF_MEASUREMENT_SAFE_STATE 20    /* uint8, 0 none, else 1 + index in SAFE_STATES */
#define OFF_MEASUREMENT_TIME 24          /* float64, s, simulated */
#define OFF_MEASUREMENT_KNEE 40          /* float64, rad, + = flexion */
#define OFF_MEASUREMENT_KNEE_VELOCITY 48 /* float64, rad/s */
#define OFF_MEASUREMENT_REF_ANGLE 96     /* float64, rad */
#define OFF_MEASUREMENT_REF_VELOCITY 104 /* float64, rad/s */

#define SIZE_COMMAND 40
#define OFF_COMMAND_SEQ 16           /* uint32, the MEASUREMENT's seq */
#define OFF_COMMAND_PAD 20           /* 4 bytes, 0 */
#define OFF_COMMAND_DUTY_FLEXOR 24   /* float64, [-1, 1], + fills */
#define OFF_COMMAND_DUTY_EXTENSOR 32 /* float64, [-1, 1] */

#define SIZE_END 24
#define OFF_END_TICKS 16  /* uint32, ticks run */
#define OFF_END_REASON 20 /* uint8, index in END_REASONS */

/* wire.py's SAFE_STATE_CODES and END_REASONS, in their order (the test checks them) */
static const char *const SAFE_STATES[] = {"hold", "vent", "descent", "brace", "brake"};
static const char *const END_REASONS[] = {"done", "client_lost", "interrupted", "impossible_state", "server_error"};
#define COUNT(array) (sizeof(array) / sizeof((array)[0]))
#define MAX_DATAGRAM 512 /* above every size: a larger datagram is read whole and dropped */

/* ---- the law's defaults: chosen on nominal_sine, about half the gain at which the duties
 * start to saturate and the knee to ring at the 100 Hz tick ---- */
#define DEFAULT_KP 20.0 /* duty per rad */
#define DEFAULT_KD 1.0  /* duty per rad/s */
#define TIMEOUT_S 5     /* a server silent this long is gone */
#define HELLO_EVERY_S 1 /* HELLO again this often until answered (a datagram can be lost) */

static const double PI = 3.14159265358979323846;

/* ---- little-endian fields, byte by byte ---- */
static uint64_t get_le(const unsigned char *p, int bytes) {
    uint64_t value = 0;
    for (int i = bytes - 1; i >= 0; --i) value = (value << 8) | p[i];
    return value;
}

static void put_le(unsigned char *p, uint64_t value, int bytes) {
    for (int i = 0; i < bytes; ++i, value >>= 8) p[i] = (unsigned char)(value & 0xFF);
}

static double get_f64(const unsigned char *p) {
    uint64_t bits = get_le(p, 8);
    double value;
    memcpy(&value, &bits, sizeof value);
    return value;
}

static void put_f64(unsigned char *p, double value) {
    uint64_t bits;
    memcpy(&bits, &value, sizeof bits);
    put_le(p, bits, 8);
}

static int doubles_are_ieee754(void) {
    const double one = 1.0;
    uint64_t bits;
    if (sizeof(double) != 8) return 0;
    memcpy(&bits, &one, sizeof bits);
    return bits == UINT64_C(0x3FF0000000000000);
}

static void put_header(unsigned char *p, int kind, uint64_t token) {
    memcpy(p + OFF_HEADER_MAGIC, "HXMJ", 4);
    put_le(p + OFF_HEADER_VERSION, WIRE_VERSION, 2);
    p[OFF_HEADER_KIND] = (unsigned char)kind;
    p[OFF_HEADER_FLAGS] = 0;
    put_le(p + OFF_HEADER_TOKEN, token, 8);
}

/* The datagram's kind if it is a message of this version of `size` bytes for its kind
 * carrying `token` (checked unless `any_token`), else -1. */
static int kind_of(const unsigned char *p, ssize_t size, uint64_t token, int any_token) {
    static const ssize_t sizes[] = {0, SIZE_HELLO, SIZE_WELCOME, SIZE_MEASUREMENT, SIZE_COMMAND, SIZE_END, SIZE_REJECT};
    int kind;
    if (size < 16 || memcmp(p + OFF_HEADER_MAGIC, "HXMJ", 4) != 0) return -1;
    if (get_le(p + OFF_HEADER_VERSION, 2) != WIRE_VERSION) return -1;
    kind = p[OFF_HEADER_KIND];
    if (kind < 1 || kind >= (int)COUNT(sizes) || size != sizes[kind]) return -1;
    if (!any_token && get_le(p + OFF_HEADER_TOKEN, 8) != token) return -1;
    return kind;
}

static uint64_t random_nonce(void) {
    uint64_t nonce = 0;
    FILE *urandom = fopen("/dev/urandom", "rb");
    if (urandom != NULL) {
        if (fread(&nonce, sizeof nonce, 1, urandom) != 1) nonce = 0;
        fclose(urandom);
    }
    if (nonce == 0) nonce = ((uint64_t)time(NULL) << 20) ^ (uint64_t)getpid() ^ (uint64_t)clock();
    return nonce;
}

static int set_timeout(int fd, int seconds) {
    struct timeval timeout;
    timeout.tv_sec = seconds;
    timeout.tv_usec = 0;
    if (setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout) == 0) return 0;
    fprintf(stderr, "pd_client: cannot set the receive timeout: %s\n", strerror(errno));
    return -1;
}

static int open_socket(const char *host, const char *port) {
    struct addrinfo hints, *found, *ai;
    int fd = -1, status;
    memset(&hints, 0, sizeof hints);
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_DGRAM;
    if ((status = getaddrinfo(host, port, &hints, &found)) != 0) {
        fprintf(stderr, "pd_client: %s:%s: %s\n", host, port, gai_strerror(status));
        return -1;
    }
    for (ai = found; ai != NULL; ai = ai->ai_next) {
        fd = socket(ai->ai_family, ai->ai_socktype, ai->ai_protocol);
        if (fd < 0) continue;
        /* connect(): send() goes to the server and recv() takes its datagrams only */
        if (connect(fd, ai->ai_addr, ai->ai_addrlen) == 0) break;
        close(fd);
        fd = -1;
    }
    freeaddrinfo(found);
    if (fd < 0) {
        fprintf(stderr, "pd_client: cannot reach %s:%s: %s\n", host, port, strerror(errno));
        return -1;
    }
    return fd;
}

/* One datagram into buf; -1 on the socket's timeout or an error (errno says which). */
static ssize_t receive(int fd, unsigned char *buf) {
    ssize_t got;
    do got = recv(fd, buf, MAX_DATAGRAM, 0);
    while (got < 0 && errno == EINTR);
    return got;
}

static int timed_out(void) { return errno == EAGAIN || errno == EWOULDBLOCK; }

/* Send HELLO every HELLO_EVERY_S s until the WELCOME to its nonce arrives in buf (0), a
 * REJECT or TIMEOUT_S s without one (-1, with the message printed). A refused send or
 * receive (no server bound yet: an ICMP "port unreachable") counts as no answer. */
static int handshake(int fd, unsigned char *buf, uint64_t nonce, unsigned long *dropped) {
    unsigned char hello[SIZE_HELLO] = {0};
    put_header(hello, KIND_HELLO, 0);
    put_le(hello + OFF_HELLO_NONCE, nonce, 8);
    if (set_timeout(fd, HELLO_EVERY_S) != 0) return -1;
    for (int waited = 0; waited < TIMEOUT_S; waited += HELLO_EVERY_S) {
        if (send(fd, hello, SIZE_HELLO, 0) != SIZE_HELLO && errno != ECONNREFUSED) {
            fprintf(stderr, "pd_client: cannot send HELLO: %s\n", strerror(errno));
            return -1;
        }
        for (;;) {
            ssize_t got = receive(fd, buf);
            int kind;
            if (got < 0) {
                if (timed_out() || errno == ECONNREFUSED) break; /* HELLO again */
                fprintf(stderr, "pd_client: receive failed: %s\n", strerror(errno));
                return -1;
            }
            kind = kind_of(buf, got, 0, 1);
            if (kind == KIND_REJECT && get_le(buf + OFF_REJECT_NONCE, 8) == nonce) {
                fprintf(stderr, "pd_client: the server refused the session (%s; it speaks version %u, this "
                                "client %d)\n", buf[OFF_REJECT_REASON] == 0 ? "wrong version" : "it already has a client",
                        (unsigned)get_le(buf + OFF_REJECT_SERVER_VERSION, 2), WIRE_VERSION);
                return -1;
            }
            if (kind == KIND_WELCOME && get_le(buf + OFF_WELCOME_NONCE, 8) == nonce)
                return set_timeout(fd, TIMEOUT_S);
            ++*dropped; /* not the answer to this HELLO */
        }
    }
    fprintf(stderr, "pd_client: no answer to HELLO for %d s; is `hurex-mj serve` running there?\n", TIMEOUT_S);
    return -1;
}

static int parse_gain(const char *text, double *gain) {
    char *end;
    *gain = strtod(text, &end);
    return end != text && *end == '\0' && isfinite(*gain) && *gain >= 0.0;
}

int main(int argc, char **argv) {
    unsigned char buf[MAX_DATAGRAM], out[SIZE_COMMAND];
    double kp = DEFAULT_KP, kd = DEFAULT_KD, sum_sq_deg = 0.0;
    unsigned long answered = 0, dropped = 0;
    uint64_t nonce, token;
    uint32_t seq, last_seq = 0;
    int fd, kind, last_safe_state = 0, answered_any = 0;
    ssize_t got;

    if (argc != 3 && argc != 5) {
        fprintf(stderr, "usage: %s HOST PORT [KP KD]  (defaults: kp %g /rad, kd %g s/rad)\n", argv[0], DEFAULT_KP,
                DEFAULT_KD);
        return 2;
    }
    if (argc == 5 && !(parse_gain(argv[3], &kp) && parse_gain(argv[4], &kd))) {
        fprintf(stderr, "pd_client: the gains must be finite numbers >= 0, got %s %s\n", argv[3], argv[4]);
        return 2;
    }
    if (!doubles_are_ieee754()) {
        fprintf(stderr, "pd_client: this host's double is not an IEEE 754 float64 in the integers' byte order; "
                        "the wire's float64 fields cannot be read here\n");
        return 1;
    }
    if ((fd = open_socket(argv[1], argv[2])) < 0) return 1;

    nonce = random_nonce();
    if (handshake(fd, buf, nonce, &dropped) != 0) return 1;
    token = get_le(buf + OFF_HEADER_TOKEN, 8);
    {
        char scenario[SCENARIO_BYTES + 1] = {0};
        memcpy(scenario, buf + OFF_WELCOME_SCENARIO, SCENARIO_BYTES);
        fprintf(stderr, "pd_client: session with %s:%s: %s, %u ticks of %g s, %s clock, deadline %g s; "
                        "kp %g /rad, kd %g s/rad\n", argv[1], argv[2], scenario,
                (unsigned)get_le(buf + OFF_WELCOME_N_TICKS, 4), get_f64(buf + OFF_WELCOME_SAMPLE_TIME),
                buf[OFF_WELCOME_CLOCK] == 0 ? "lockstep" : "real-time", get_f64(buf + OFF_WELCOME_DEADLINE), kp, kd);
    }

    /* one COMMAND per MEASUREMENT, until END */
    for (;;) {
        if ((got = receive(fd, buf)) < 0) {
            if (timed_out())
                fprintf(stderr, "pd_client: no datagram from the server for %d s; giving up\n", TIMEOUT_S);
            else
                fprintf(stderr, "pd_client: receive failed: %s\n", strerror(errno));
            return 1;
        }
        kind = kind_of(buf, got, token, 0);
        if (kind == KIND_END) {
            unsigned reason = buf[OFF_END_REASON];
            fprintf(stderr, "pd_client: END after %u ticks (%s)\n", (unsigned)get_le(buf + OFF_END_TICKS, 4),
                    reason < COUNT(END_REASONS) ? END_REASONS[reason] : "unknown reason");
            if (dropped > 0) fprintf(stderr, "pd_client: %lu datagrams dropped\n", dropped);
            printf("pd_client: %lu ticks, RMSE %.10g deg\n", answered,
                   answered > 0 ? sqrt(sum_sq_deg / (double)answered) : 0.0);
            close(fd);
            return reason == 0 ? 0 : 1;
        }
        if (kind != KIND_MEASUREMENT) {
            ++dropped; /* malformed, another session's, or a repeated WELCOME */
            continue;
        }
        seq = (uint32_t)get_le(buf + OFF_MEASUREMENT_SEQ, 4);
        if (answered_any && seq <= last_seq) {
            /* the server sends a MEASUREMENT again when its COMMAND is overdue (a datagram can
             * be lost): the same COMMAND again, not a new tick; an older seq is stale */
            if (seq == last_seq && send(fd, out, SIZE_COMMAND, 0) != SIZE_COMMAND) {
                fprintf(stderr, "pd_client: cannot send COMMAND %u again: %s\n", (unsigned)seq, strerror(errno));
                return 1;
            }
            continue;
        }
        {
            int safe_state = buf[OFF_MEASUREMENT_SAFE_STATE];
            double e = get_f64(buf + OFF_MEASUREMENT_REF_ANGLE) - get_f64(buf + OFF_MEASUREMENT_KNEE);
            double de = get_f64(buf + OFF_MEASUREMENT_REF_VELOCITY) - get_f64(buf + OFF_MEASUREMENT_KNEE_VELOCITY);
            double duty = kp * e + kd * de;

            duty = duty > 1.0 ? 1.0 : (duty < -1.0 ? -1.0 : duty);
            if (!isfinite(duty)) duty = 0.0; /* a NaN reading: close both valves */
            if (safe_state != last_safe_state && safe_state > 0 && safe_state <= (int)COUNT(SAFE_STATES))
                fprintf(stderr, "pd_client: t = %.3f s: the supervisor is in its %s safe state\n",
                        get_f64(buf + OFF_MEASUREMENT_TIME), SAFE_STATES[safe_state - 1]);
            last_safe_state = safe_state;

            memset(out, 0, sizeof out);
            put_header(out, KIND_COMMAND, token);
            put_le(out + OFF_COMMAND_SEQ, seq, 4);
            memset(out + OFF_COMMAND_PAD, 0, 4);
            put_f64(out + OFF_COMMAND_DUTY_FLEXOR, duty);
            put_f64(out + OFF_COMMAND_DUTY_EXTENSOR, -duty);
            if (send(fd, out, SIZE_COMMAND, 0) != SIZE_COMMAND) {
                fprintf(stderr, "pd_client: cannot send COMMAND %u: %s\n", (unsigned)seq, strerror(errno));
                return 1;
            }
            sum_sq_deg += (e * 180.0 / PI) * (e * 180.0 / PI);
            ++answered;
            answered_any = 1;
            last_seq = seq;
        }
    }
}

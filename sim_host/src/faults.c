/* Fault injection: spec parser, plant-side faults, the faulty bus link. See marv_sim/faults.h. */
#include "marv_sim/faults.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define COUNT_OF(a) (sizeof(a) / sizeof((a)[0]))
#define SPEC_IN_MSG 120 /* a spec is quoted in messages up to this many characters */

/* The keys of each kind: the first `required` of them must be given. */
typedef struct {
    const char *name;
    int required;
    const char *keys[8];
} kind_info;

static const kind_info KINDS[MARV_SIM_FK_COUNT] = {
    {"loss", 2, {"dir", "p", "from", "until", NULL}},
    {"burst", 3, {"dir", "every", "len", "phase", "from", "until", NULL}},
    {"delay", 2, {"dir", "ms", "jitter", "from", "until", NULL}},
    {"dup", 2, {"dir", "p", "from", "until", NULL}},
    {"corrupt", 2, {"dir", "p", "bits", "from", "until", NULL}},
    {"reorder", 2, {"dir", "p", "from", "until", NULL}},
    {"silent", 1, {"frames", "from", "until", NULL}},
    {"stop", 1, {"at", NULL}},
    {"hitch", 1, {"mode", "hitch", "std", "counts", "p", "from", "until", NULL}},
    {"ticks", 0, {"left", "right", NULL}},
    {"theta", 1, {"scale", NULL}},
    {"lengths", 1, {"scale", NULL}},
    {"hitch-offset", 1, {"deg", "hitch", NULL}},
};

static const char *const HITCH_MODES[] = {"stuck", "noise", "jump", "spike", "invalid"};

const char *marv_sim_fault_kind_name(marv_sim_fault_kind k)
{
    return (unsigned)k < (unsigned)MARV_SIM_FK_COUNT ? KINDS[k].name : "?";
}

int marv_sim_fault_is_bus(marv_sim_fault_kind k)
{
    return k == MARV_SIM_FK_LOSS || k == MARV_SIM_FK_BURST || k == MARV_SIM_FK_DELAY ||
           k == MARV_SIM_FK_DUP || k == MARV_SIM_FK_CORRUPT || k == MARV_SIM_FK_REORDER ||
           k == MARV_SIM_FK_SILENT || k == MARV_SIM_FK_STOP;
}

void marv_sim_faults_default(marv_sim_fault_set *s)
{
    if (s != NULL) {
        memset(s, 0, sizeof(*s));
        s->seed = 1u;
    }
}

/* ------------------------------------------------------------------ parsing */

typedef struct {
    const char *spec;
    char *err;
    size_t errlen;
} ctx;

static int fail(const ctx *c, const char *fmt, ...)
{
    va_list ap;
    int used;
    if (c->err == NULL || c->errlen == 0u) {
        return MARV_SIM_FAULTS_E_SPEC;
    }
    used = snprintf(c->err, c->errlen, "fault '%.*s%s': ", SPEC_IN_MSG, c->spec,
                    strlen(c->spec) > SPEC_IN_MSG ? "..." : "");
    if (used > 0 && (size_t)used < c->errlen) {
        va_start(ap, fmt);
        vsnprintf(c->err + used, c->errlen - (size_t)used, fmt, ap);
        va_end(ap);
    }
    return MARV_SIM_FAULTS_E_SPEC;
}

static int number(const ctx *c, const char *key, const char *text, double *out)
{
    char *end;
    double v;
    errno = 0;
    v = strtod(text, &end);
    if (text[0] == '\0' || isspace((unsigned char)text[0]) || end == text || *end != '\0' ||
        errno != 0 || !isfinite(v)) {
        return fail(c, "%s: not a number: '%s'", key, text);
    }
    *out = v;
    return 0;
}

static int probability(const ctx *c, const char *key, const char *text, double *out)
{
    if (number(c, key, text, out) != 0) {
        return MARV_SIM_FAULTS_E_SPEC;
    }
    if (!(*out >= 0.0 && *out <= 1.0)) {
        return fail(c, "%s: must be a probability in [0, 1] (got %s)", key, text);
    }
    return 0;
}

static int nonneg(const ctx *c, const char *key, const char *text, double max, double *out)
{
    if (number(c, key, text, out) != 0) {
        return MARV_SIM_FAULTS_E_SPEC;
    }
    if (!(*out >= 0.0 && *out <= max)) {
        return fail(c, "%s: must be in [0, %g] (got %s)", key, max, text);
    }
    return 0;
}

static int integer(const ctx *c, const char *key, const char *text, double lo, double hi,
                   double *out)
{
    if (number(c, key, text, out) != 0) {
        return MARV_SIM_FAULTS_E_SPEC;
    }
    if (*out != floor(*out) || *out < lo || *out > hi) {
        return fail(c, "%s: must be an integer in %.0f..%.0f (got %s)", key, lo, hi, text);
    }
    return 0;
}

static int known_key(const kind_info *k, const char *key)
{
    int i;
    for (i = 0; i < 8 && k->keys[i] != NULL; ++i) {
        if (strcmp(k->keys[i], key) == 0) {
            return i;
        }
    }
    return -1;
}

static void list_keys(const kind_info *k, char *buf, size_t n)
{
    size_t used = 0;
    int i;
    buf[0] = '\0';
    for (i = 0; i < 8 && k->keys[i] != NULL && used < n; ++i) {
        const int w = snprintf(buf + used, n - used, "%s%s", i ? ", " : "", k->keys[i]);
        if (w < 0) {
            break;
        }
        used += (size_t)w;
    }
}

#define HOUR_S 3600.0
#define HOUR_MS 3600000.0

/* One key=value of a fault of kind f->kind. */
static int take_value(const ctx *c, marv_sim_fault *f, const char *key, const char *val)
{
    double d = 0.0;
    size_t i;
    if (strcmp(key, "dir") == 0) {
        if (strcmp(val, "sensor") == 0) {
            f->dirs = MARV_SIM_DIR_SENSOR;
        } else if (strcmp(val, "cmd") == 0) {
            f->dirs = MARV_SIM_DIR_CMD;
        } else if (strcmp(val, "both") == 0) {
            f->dirs = MARV_SIM_DIR_SENSOR | MARV_SIM_DIR_CMD;
        } else {
            return fail(c, "dir: sensor, cmd or both (got '%s')", val);
        }
        return 0;
    }
    if (strcmp(key, "frames") == 0) {
        if (strcmp(val, "odom") == 0) {
            f->frames = MARV_SIM_SILENT_ODOM;
        } else if (strcmp(val, "hitch") == 0) {
            f->frames = MARV_SIM_SILENT_HITCH;
        } else if (strcmp(val, "all") == 0) {
            f->frames = MARV_SIM_SILENT_ODOM | MARV_SIM_SILENT_HITCH;
        } else {
            return fail(c, "frames: odom, hitch or all (got '%s')", val);
        }
        return 0;
    }
    if (strcmp(key, "mode") == 0) {
        for (i = 0; i < COUNT_OF(HITCH_MODES); ++i) {
            if (strcmp(val, HITCH_MODES[i]) == 0) {
                f->mode = (int)i;
                return 0;
            }
        }
        return fail(c, "mode: stuck, noise, jump, spike or invalid (got '%s')", val);
    }
    if (strcmp(key, "p") == 0) {
        f->has_p = 1;
        return probability(c, key, val, &f->p);
    }
    if (strcmp(key, "from") == 0 || strcmp(key, "at") == 0) {
        return nonneg(c, key, val, 1e6, &f->from_s);
    }
    if (strcmp(key, "until") == 0) {
        return nonneg(c, key, val, 1e6, &f->until_s);
    }
    if (strcmp(key, "every") == 0) {
        if (nonneg(c, key, val, HOUR_MS, &f->every_ms) != 0) {
            return MARV_SIM_FAULTS_E_SPEC;
        }
        return f->every_ms > 0.0 ? 0 : fail(c, "every: must be > 0 ms");
    }
    if (strcmp(key, "len") == 0) {
        return nonneg(c, key, val, HOUR_MS, &f->len_ms);
    }
    if (strcmp(key, "phase") == 0) {
        return nonneg(c, key, val, HOUR_MS, &f->phase_ms);
    }
    if (strcmp(key, "ms") == 0) {
        return nonneg(c, key, val, 10000.0, &f->ms);
    }
    if (strcmp(key, "jitter") == 0) {
        return nonneg(c, key, val, 10000.0, &f->jitter_ms);
    }
    if (strcmp(key, "bits") == 0) {
        if (integer(c, key, val, 1.0, 8.0, &d) != 0) {
            return MARV_SIM_FAULTS_E_SPEC;
        }
        f->bits = (int)d;
        return 0;
    }
    if (strcmp(key, "hitch") == 0) {
        if (integer(c, key, val, 1.0, (double)MARV_SIM_MAX_TRAILERS, &d) != 0) {
            return MARV_SIM_FAULTS_E_SPEC;
        }
        f->hitch = (int)d;
        return 0;
    }
    if (strcmp(key, "std") == 0) {
        if (number(c, key, val, &f->value) != 0) {
            return MARV_SIM_FAULTS_E_SPEC;
        }
        return f->value > 0.0 && f->value <= 4096.0 ? 0
                                                     : fail(c, "std: must be in (0, 4096] counts");
    }
    if (strcmp(key, "counts") == 0) {
        if (integer(c, key, val, -65536.0, 65536.0, &f->value) != 0) {
            return MARV_SIM_FAULTS_E_SPEC;
        }
        return f->value != 0.0 ? 0 : fail(c, "counts: must not be 0");
    }
    if (strcmp(key, "left") == 0 || strcmp(key, "right") == 0) {
        if (integer(c, key, val, 0.0, 4294967295.0, &d) != 0) {
            return MARV_SIM_FAULTS_E_SPEC;
        }
        if (key[0] == 'l') {
            f->has_left = 1;
            f->left = (uint32_t)d;
        } else {
            f->has_right = 1;
            f->right = (uint32_t)d;
        }
        return 0;
    }
    if (strcmp(key, "scale") == 0) {
        if (number(c, key, val, &f->value) != 0) {
            return MARV_SIM_FAULTS_E_SPEC;
        }
        return f->value >= 0.2 && f->value <= 5.0 ? 0 : fail(c, "scale: must be in [0.2, 5]");
    }
    if (strcmp(key, "deg") == 0) {
        if (number(c, key, val, &f->value) != 0) {
            return MARV_SIM_FAULTS_E_SPEC;
        }
        return fabs(f->value) < 90.0 ? 0 : fail(c, "deg: must be within (-90, 90)");
    }
    return fail(c, "%s: internal: no reader", key);
}

/* The cross-key rules of a parsed fault. */
static int check_fault(const ctx *c, const marv_sim_fault *f, const int given[8])
{
    const kind_info *k = &KINDS[f->kind];
    int i;
    for (i = 0; i < k->required; ++i) {
        if (!given[i]) {
            return fail(c, "%s: missing (a %s fault needs %s)", k->keys[i], k->name,
                        f->kind == MARV_SIM_FK_BURST ? "dir, every and len"
                        : f->kind == MARV_SIM_FK_SILENT ? "frames=odom|hitch|all"
                        : f->kind == MARV_SIM_FK_STOP ? "at=S"
                        : f->kind == MARV_SIM_FK_HITCH ? "mode=stuck|noise|jump|spike|invalid"
                        : f->kind == MARV_SIM_FK_HITCH_OFFSET ? "deg"
                        : f->kind == MARV_SIM_FK_THETA || f->kind == MARV_SIM_FK_LENGTHS
                            ? "scale"
                        : f->kind == MARV_SIM_FK_DELAY ? "dir and ms"
                                                       : "dir and p");
        }
    }
    if (f->until_s <= f->from_s) {
        return fail(c, "until: must be after from");
    }
    switch (f->kind) {
    case MARV_SIM_FK_BURST:
        if (!(f->len_ms > 0.0 && f->len_ms < f->every_ms)) {
            return fail(c, "len: must be in (0, every) ms");
        }
        if (f->phase_ms >= f->every_ms) {
            return fail(c, "phase: must be below every");
        }
        break;
    case MARV_SIM_FK_TICKS:
        if (!f->has_left && !f->has_right) {
            return fail(c, "left/right: give at least one start value");
        }
        break;
    case MARV_SIM_FK_HITCH:
        if (f->mode == MARV_SIM_HITCH_NOISE && !(f->value > 0.0)) {
            return fail(c, "std: missing (mode=noise needs std=COUNTS)");
        }
        if ((f->mode == MARV_SIM_HITCH_JUMP || f->mode == MARV_SIM_HITCH_SPIKE) &&
            f->value == 0.0) {
            return fail(c, "counts: missing (mode=%s needs counts=C)", HITCH_MODES[f->mode]);
        }
        if (f->mode == MARV_SIM_HITCH_SPIKE && !f->has_p) {
            return fail(c, "p: missing (mode=spike needs p=P)");
        }
        if (f->has_p && f->mode != MARV_SIM_HITCH_SPIKE && f->mode != MARV_SIM_HITCH_INVALID) {
            return fail(c, "p: only for mode=spike or mode=invalid");
        }
        if (f->value != 0.0 && f->mode != MARV_SIM_HITCH_NOISE &&
            f->mode != MARV_SIM_HITCH_JUMP && f->mode != MARV_SIM_HITCH_SPIKE) {
            return fail(c, "std/counts: not for mode=%s", HITCH_MODES[f->mode]);
        }
        if (given[2] && f->mode != MARV_SIM_HITCH_NOISE) {
            return fail(c, "std: only for mode=noise");
        }
        if (given[3] && f->mode != MARV_SIM_HITCH_JUMP && f->mode != MARV_SIM_HITCH_SPIKE) {
            return fail(c, "counts: only for mode=jump or mode=spike");
        }
        break;
    default:
        break;
    }
    return 0;
}

int marv_sim_faults_add(marv_sim_fault_set *s, const char *spec, char *err, size_t errlen)
{
    ctx c;
    char buf[512], keys[160];
    char *p, *colon, *item;
    marv_sim_fault f;
    const kind_info *k = NULL;
    int given[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    int i;
    c.spec = spec != NULL ? spec : "";
    c.err = err;
    c.errlen = errlen;
    if (s == NULL || spec == NULL) {
        return fail(&c, "internal: NULL argument");
    }
    if (strlen(spec) >= sizeof(buf)) {
        return fail(&c, "too long (at most %zu characters)", sizeof(buf) - 1u);
    }
    if (s->n >= MARV_SIM_FAULTS_MAX) {
        fail(&c, "too many faults (at most %d)", MARV_SIM_FAULTS_MAX);
        return MARV_SIM_FAULTS_E_FULL;
    }
    memcpy(buf, spec, strlen(spec) + 1u);
    memset(&f, 0, sizeof(f));
    f.until_s = HUGE_VAL;
    f.bits = 1;
    colon = strchr(buf, ':');
    if (colon != NULL) {
        *colon = '\0';
    }
    for (i = 0; i < (int)MARV_SIM_FK_COUNT; ++i) {
        if (strcmp(buf, KINDS[i].name) == 0) {
            k = &KINDS[i];
            f.kind = (marv_sim_fault_kind)i;
        }
    }
    if (k == NULL) {
        char names[200];
        size_t used = 0;
        names[0] = '\0';
        for (i = 0; i < (int)MARV_SIM_FK_COUNT && used < sizeof(names); ++i) {
            const int w = snprintf(names + used, sizeof(names) - used, "%s%s", i ? ", " : "",
                                   KINDS[i].name);
            if (w < 0) {
                break;
            }
            used += (size_t)w;
        }
        return fail(&c, "unknown kind '%s' (one of: %s)", buf, names);
    }
    list_keys(k, keys, sizeof(keys));
    p = colon != NULL ? colon + 1 : NULL;
    if (p != NULL && *p == '\0') {
        return fail(&c, "nothing after ':' (keys of %s: %s)", k->name, keys);
    }
    while (p != NULL) {
        char *eq, *next = strchr(p, ',');
        int ki;
        if (next != NULL) {
            *next = '\0';
        }
        item = p;
        p = next != NULL ? next + 1 : NULL;
        eq = strchr(item, '=');
        if (eq == NULL || eq == item) {
            return fail(&c, "'%s': not KEY=VALUE (keys of %s: %s)", item, k->name, keys);
        }
        *eq = '\0';
        ki = known_key(k, item);
        if (ki < 0) {
            return fail(&c, "unknown key '%s' for %s (keys: %s)", item, k->name, keys);
        }
        if (given[ki]) {
            return fail(&c, "%s: given twice", item);
        }
        given[ki] = 1;
        if (take_value(&c, &f, item, eq + 1) != 0) {
            return MARV_SIM_FAULTS_E_SPEC;
        }
    }
    if (check_fault(&c, &f, given) != 0) {
        return MARV_SIM_FAULTS_E_SPEC;
    }
    s->f[s->n++] = f;
    return 0;
}

/* ------------------------------------------------------------------ formatting */

static size_t put(char *buf, size_t n, size_t used, const char *fmt, ...)
{
    va_list ap;
    int w;
    if (used >= n) {
        return used;
    }
    va_start(ap, fmt);
    w = vsnprintf(buf + used, n - used, fmt, ap);
    va_end(ap);
    return w < 0 ? used : used + (size_t)w;
}

/* The shortest of %.15g..%.17g that reads back as the same double. */
static const char *num(double v, char *b)
{
    int prec;
    for (prec = 15; prec < 17; ++prec) {
        snprintf(b, 32, "%.*g", prec, v);
        if (strtod(b, NULL) == v) {
            return b;
        }
    }
    snprintf(b, 32, "%.17g", v);
    return b;
}

static size_t put_window(const marv_sim_fault *f, char *buf, size_t n, size_t u)
{
    char b[32];
    if (f->from_s > 0.0) {
        u = put(buf, n, u, ",from=%s", num(f->from_s, b));
    }
    if (f->until_s < HUGE_VAL) {
        u = put(buf, n, u, ",until=%s", num(f->until_s, b));
    }
    return u;
}

int marv_sim_fault_format(const marv_sim_fault *f, char *buf, size_t n)
{
    static const char *const dirs[] = {"?", "sensor", "cmd", "both"};
    static const char *const frames[] = {"?", "odom", "hitch", "all"};
    size_t u;
    char b1[32], b2[32], b3[32];
    if (f == NULL || buf == NULL || n == 0u) {
        return -1;
    }
    buf[0] = '\0';
    u = put(buf, n, 0u, "%s", marv_sim_fault_kind_name(f->kind));
    switch (f->kind) {
    case MARV_SIM_FK_LOSS:
    case MARV_SIM_FK_DUP:
    case MARV_SIM_FK_REORDER:
        u = put(buf, n, u, ":dir=%s,p=%s", dirs[f->dirs & 3u], num(f->p, b1));
        u = put_window(f, buf, n, u);
        break;
    case MARV_SIM_FK_CORRUPT:
        u = put(buf, n, u, ":dir=%s,p=%s,bits=%d", dirs[f->dirs & 3u], num(f->p, b1), f->bits);
        u = put_window(f, buf, n, u);
        break;
    case MARV_SIM_FK_BURST:
        u = put(buf, n, u, ":dir=%s,every=%s,len=%s", dirs[f->dirs & 3u], num(f->every_ms, b1),
                num(f->len_ms, b2));
        if (f->phase_ms > 0.0) {
            u = put(buf, n, u, ",phase=%s", num(f->phase_ms, b3));
        }
        u = put_window(f, buf, n, u);
        break;
    case MARV_SIM_FK_DELAY:
        u = put(buf, n, u, ":dir=%s,ms=%s", dirs[f->dirs & 3u], num(f->ms, b1));
        if (f->jitter_ms > 0.0) {
            u = put(buf, n, u, ",jitter=%s", num(f->jitter_ms, b2));
        }
        u = put_window(f, buf, n, u);
        break;
    case MARV_SIM_FK_SILENT:
        u = put(buf, n, u, ":frames=%s", frames[f->frames & 3u]);
        u = put_window(f, buf, n, u);
        break;
    case MARV_SIM_FK_STOP:
        u = put(buf, n, u, ":at=%s", num(f->from_s, b1));
        break;
    case MARV_SIM_FK_HITCH:
        u = put(buf, n, u, ":mode=%s", HITCH_MODES[f->mode]);
        if (f->hitch > 0) {
            u = put(buf, n, u, ",hitch=%d", f->hitch);
        }
        if (f->mode == MARV_SIM_HITCH_NOISE) {
            u = put(buf, n, u, ",std=%s", num(f->value, b1));
        } else if (f->mode == MARV_SIM_HITCH_JUMP || f->mode == MARV_SIM_HITCH_SPIKE) {
            u = put(buf, n, u, ",counts=%s", num(f->value, b1));
        }
        if (f->has_p) {
            u = put(buf, n, u, ",p=%s", num(f->p, b2));
        }
        u = put_window(f, buf, n, u);
        break;
    case MARV_SIM_FK_TICKS:
        u = put(buf, n, u, ":");
        if (f->has_left) {
            u = put(buf, n, u, "left=%lu%s", (unsigned long)f->left, f->has_right ? "," : "");
        }
        if (f->has_right) {
            u = put(buf, n, u, "right=%lu", (unsigned long)f->right);
        }
        break;
    case MARV_SIM_FK_THETA:
    case MARV_SIM_FK_LENGTHS:
        u = put(buf, n, u, ":scale=%s", num(f->value, b1));
        break;
    case MARV_SIM_FK_HITCH_OFFSET:
        u = put(buf, n, u, ":deg=%s", num(f->value, b1));
        if (f->hitch > 0) {
            u = put(buf, n, u, ",hitch=%d", f->hitch);
        }
        break;
    case MARV_SIM_FK_COUNT:
    default:
        break;
    }
    return (int)u;
}

/* ------------------------------------------------------------------ checks, plant side */

int marv_sim_faults_check(const marv_sim_fault_set *s, int live, int n_trailers, char *err,
                          size_t errlen)
{
    int i;
    char spec[MARV_SIM_FAULT_SPEC_MAX];
    if (s == NULL) {
        return 0;
    }
    for (i = 0; i < s->n; ++i) {
        const marv_sim_fault *f = &s->f[i];
        marv_sim_fault_format(f, spec, sizeof(spec));
        if (!live && marv_sim_fault_is_bus(f->kind)) {
            if (err != NULL && errlen > 0u) {
                snprintf(err, errlen, "fault '%s': a bus fault, live mode only (marv_sim live)",
                         spec);
            }
            return MARV_SIM_FAULTS_E_MODE;
        }
        if (f->hitch > n_trailers) {
            if (err != NULL && errlen > 0u) {
                snprintf(err, errlen, "fault '%s': hitch: %d, but the vehicle has %d trailer%s",
                         spec, f->hitch, n_trailers, n_trailers == 1 ? "" : "s");
            }
            return MARV_SIM_FAULTS_E_MODE;
        }
    }
    return 0;
}

void marv_sim_faults_apply_plant(const marv_sim_fault_set *s, marv_sim_plant_params *p)
{
    int i, j;
    if (s == NULL || p == NULL) {
        return;
    }
    for (i = 0; i < s->n; ++i) {
        const marv_sim_fault *f = &s->f[i];
        if (f->kind == MARV_SIM_FK_THETA) {
            for (j = 0; j < 6; ++j) {
                p->theta[j] *= f->value;
            }
        } else if (f->kind == MARV_SIM_FK_LENGTHS) {
            for (j = 1; j <= p->n_trailers && j < MARV_SIM_MAX_ELEMENTS; ++j) {
                p->L[j] *= f->value;
            }
        }
    }
}

void marv_sim_faults_apply_sensors(const marv_sim_fault_set *s, marv_sim_sensor_params *p)
{
    int i, j;
    if (s == NULL || p == NULL) {
        return;
    }
    for (i = 0; i < s->n; ++i) {
        const marv_sim_fault *f = &s->f[i];
        if (f->kind == MARV_SIM_FK_TICKS) {
            if (f->has_left) {
                p->initial_ticks[0] = f->left;
            }
            if (f->has_right) {
                p->initial_ticks[1] = f->right;
            }
        }
    }
    for (j = 1; j < MARV_SIM_MAX_ELEMENTS; ++j) {
        /* the encoder reads sign * gamma + offset: a zero error of D shows as D more */
        p->hitch_offset[j] += marv_sim_faults_hitch_offset(s, j);
    }
}

double marv_sim_faults_hitch_offset(const marv_sim_fault_set *s, int i)
{
    double sum = 0.0;
    int k;
    if (s == NULL) {
        return 0.0;
    }
    for (k = 0; k < s->n; ++k) {
        const marv_sim_fault *f = &s->f[k];
        if (f->kind == MARV_SIM_FK_HITCH_OFFSET && (f->hitch == 0 || f->hitch == i)) {
            sum += f->value * MARV_SIM_DEG2RAD;
        }
    }
    return sum;
}

static int active(const marv_sim_fault *f, double t_s)
{
    return t_s >= f->from_s && t_s < f->until_s;
}

/* A stream of its own for each fault and direction, from the set's seed. */
static void seed_stream(marv_sim_rng *r, uint64_t seed, int index, unsigned dir)
{
    marv_sim_rng mix;
    marv_sim_rng_seed(&mix, seed ^ (UINT64_C(0xD1B54A32D192ED03) * (uint64_t)(index + 1)) ^
                                ((uint64_t)dir << 56));
    marv_sim_rng_seed(r, marv_sim_rng_next(&mix));
}

void marv_sim_hitch_faults_init(marv_sim_hitch_faults *h, const marv_sim_fault_set *s)
{
    int i;
    memset(h, 0, sizeof(*h));
    h->set = s;
    for (i = 0; s != NULL && i < s->n; ++i) {
        seed_stream(&h->rng[i], s->seed, i, 0u);
    }
}

static uint32_t wrap_count(double c, uint32_t res)
{
    double m = fmod(c, (double)res);
    if (m < 0.0) {
        m += (double)res;
    }
    if (m >= (double)res) {
        m = 0.0;
    }
    return (uint32_t)m;
}

void marv_sim_hitch_faults_apply(marv_sim_hitch_faults *h, double t_s, int n,
                                 uint32_t counts_per_rev, uint32_t counts[],
                                 unsigned *valid_bits)
{
    int k, i;
    if (h == NULL || h->set == NULL || counts == NULL || counts_per_rev < 2u) {
        return;
    }
    for (k = 0; k < h->set->n; ++k) {
        const marv_sim_fault *f = &h->set->f[k];
        if (f->kind != MARV_SIM_FK_HITCH) {
            continue;
        }
        for (i = 1; i <= n && i < MARV_SIM_MAX_ELEMENTS; ++i) {
            double add = 0.0;
            if (f->hitch != 0 && f->hitch != i) {
                continue;
            }
            if (!active(f, t_s)) {
                if (t_s >= f->until_s) {
                    h->stuck_have[k][i] = 0; /* a stuck reading comes unstuck */
                }
                continue;
            }
            switch ((marv_sim_hitch_mode)f->mode) {
            case MARV_SIM_HITCH_STUCK:
                if (!h->stuck_have[k][i]) {
                    h->stuck_have[k][i] = 1;
                    h->stuck_count[k][i] = counts[i];
                }
                counts[i] = h->stuck_count[k][i];
                h->altered_readings++;
                break;
            case MARV_SIM_HITCH_NOISE:
                add = floor(f->value * marv_sim_rng_normal(&h->rng[k]) + 0.5);
                break;
            case MARV_SIM_HITCH_JUMP:
                add = f->value;
                break;
            case MARV_SIM_HITCH_SPIKE:
                if (marv_sim_rng_uniform(&h->rng[k]) < f->p) {
                    add = f->value;
                }
                break;
            case MARV_SIM_HITCH_INVALID:
                if (!f->has_p || marv_sim_rng_uniform(&h->rng[k]) < f->p) {
                    if (valid_bits != NULL) {
                        *valid_bits &= ~(1u << (i - 1));
                    }
                    counts[i] = 0u; /* what an encoder in error sends: nothing meaningful */
                    h->invalid_readings++;
                }
                break;
            default:
                break;
            }
            if (add != 0.0) {
                counts[i] = wrap_count((double)counts[i] + add, counts_per_rev);
                h->altered_readings++;
            }
        }
    }
}

/* ------------------------------------------------------------------ the bus link */

void marv_sim_link_init(marv_sim_link *l, const marv_sim_fault_set *s, unsigned dir)
{
    int i;
    memset(l, 0, sizeof(*l));
    l->set = s;
    l->dir = dir;
    l->last_release_us = INT64_MIN;
    for (i = 0; s != NULL && i < s->n; ++i) {
        seed_stream(&l->rng[i], s->seed, i, dir);
    }
}

static void enqueue(marv_sim_link *l, const marv_can_frame *f, int64_t release_us)
{
    int at;
    if (l->n >= MARV_SIM_LINK_QUEUE) {
        l->st.overflow++;
        l->st.dropped++;
        return;
    }
    if (release_us < l->last_release_us) {
        release_us = l->last_release_us; /* the link keeps the order of its frames */
    }
    at = (l->head + l->n) % MARV_SIM_LINK_QUEUE;
    l->q[at].f = *f;
    l->q[at].release_us = release_us;
    l->last_release_us = release_us;
    l->n++;
}

static int in_burst(const marv_sim_fault *f, double t_s)
{
    /* to the microsecond (times are microseconds in live mode): 1.1 s is in the second burst's
     * gap, not 1 ns before it */
    const double t_ms = floor((t_s - f->from_s) * 1e6 + 0.5) * 1e-3 - f->phase_ms;
    double pos;
    if (t_ms < 0.0) {
        return 0;
    }
    pos = fmod(t_ms, f->every_ms);
    return pos < f->len_ms;
}

static void flip_bits(marv_sim_rng *r, marv_can_frame *f, int bits)
{
    unsigned flipped[8];
    const unsigned nbits = (unsigned)(f->len > 0u ? f->len : 1u) * 8u;
    int k = 0, j, again;
    while (k < bits && k < (int)nbits) {
        const unsigned b = (unsigned)(marv_sim_rng_next(r) % nbits);
        again = 0;
        for (j = 0; j < k; ++j) {
            if (flipped[j] == b) {
                again = 1;
            }
        }
        if (again) {
            continue;
        }
        flipped[k++] = b;
        f->data[b / 8u] = (uint8_t)(f->data[b / 8u] ^ (1u << (b % 8u)));
    }
}

void marv_sim_link_push(marv_sim_link *l, const marv_can_frame *in, int64_t now_us, double t_s)
{
    marv_can_frame f = *in;
    int copies = 1, hold = 0, k, c;
    double delay_ms = 0.0;
    int delayed = 0;
    if (l == NULL || in == NULL) {
        return;
    }
    l->st.frames++;
    for (k = 0; l->set != NULL && k < l->set->n; ++k) {
        const marv_sim_fault *ft = &l->set->f[k];
        marv_sim_rng *r = &l->rng[k];
        if ((ft->dirs & l->dir) == 0u || !active(ft, t_s)) {
            continue;
        }
        switch (ft->kind) {
        case MARV_SIM_FK_LOSS:
            if (marv_sim_rng_uniform(r) < ft->p) {
                l->st.dropped++;
                return;
            }
            break;
        case MARV_SIM_FK_BURST:
            if (in_burst(ft, t_s)) {
                l->st.dropped++;
                l->st.burst_dropped++;
                return;
            }
            break;
        case MARV_SIM_FK_CORRUPT:
            if (marv_sim_rng_uniform(r) < ft->p) {
                flip_bits(r, &f, ft->bits);
                l->st.corrupted++;
            }
            break;
        case MARV_SIM_FK_DUP:
            if (marv_sim_rng_uniform(r) < ft->p) {
                copies++;
                l->st.duplicated++;
            }
            break;
        case MARV_SIM_FK_REORDER:
            if (!l->held && marv_sim_rng_uniform(r) < ft->p) {
                hold = 1;
            }
            break;
        case MARV_SIM_FK_DELAY: {
            double d = ft->ms;
            if (ft->jitter_ms > 0.0) {
                d += ft->jitter_ms * (2.0 * marv_sim_rng_uniform(r) - 1.0);
            }
            if (d > 0.0) {
                delay_ms += d;
                delayed = 1;
            }
            break;
        }
        default:
            break;
        }
    }
    if (delayed) {
        l->st.delayed++;
    }
    if (hold) {
        l->held = 1;
        l->held_f = f;
        l->held_since_us = now_us;
        l->st.reordered++;
        return;
    }
    for (c = 0; c < copies; ++c) {
        enqueue(l, &f, now_us + (int64_t)llround(delay_ms * 1000.0));
    }
    if (l->held && l->held_f.id == f.id) {
        /* the held frame goes after its successor */
        enqueue(l, &l->held_f, now_us + (int64_t)llround(delay_ms * 1000.0));
        l->held = 0;
    }
}

int marv_sim_link_pop(marv_sim_link *l, int64_t now_us, marv_can_frame *out)
{
    if (l == NULL || out == NULL) {
        return 0;
    }
    if (l->held && now_us - l->held_since_us >= MARV_SIM_REORDER_HOLD_US) {
        enqueue(l, &l->held_f, now_us); /* no successor came: let it go */
        l->held = 0;
    }
    if (l->n == 0 || l->q[l->head].release_us > now_us) {
        return 0;
    }
    *out = l->q[l->head].f;
    l->head = (l->head + 1) % MARV_SIM_LINK_QUEUE;
    l->n--;
    return 1;
}

int64_t marv_sim_link_next_us(const marv_sim_link *l)
{
    int64_t t = INT64_MAX;
    if (l == NULL) {
        return t;
    }
    if (l->n > 0) {
        t = l->q[l->head].release_us;
    }
    if (l->held && l->held_since_us + MARV_SIM_REORDER_HOLD_US < t) {
        t = l->held_since_us + MARV_SIM_REORDER_HOLD_US;
    }
    return t;
}

int marv_sim_faults_silent(const marv_sim_fault_set *s, uint32_t id, double t_s)
{
    int k;
    unsigned want;
    if (s == NULL) {
        return 0;
    }
    want = id == MARV_PROTO_ID_WHEEL_ODOM ? MARV_SIM_SILENT_ODOM
           : id == MARV_PROTO_ID_HITCH    ? MARV_SIM_SILENT_HITCH
                                          : 0u;
    for (k = 0; k < s->n; ++k) {
        const marv_sim_fault *f = &s->f[k];
        if (f->kind == MARV_SIM_FK_SILENT && (f->frames & want) != 0u && active(f, t_s)) {
            return 1;
        }
    }
    return 0;
}

double marv_sim_faults_next_stop(const marv_sim_fault_set *s, double after_s)
{
    double t = HUGE_VAL;
    int k;
    if (s == NULL) {
        return t;
    }
    for (k = 0; k < s->n; ++k) {
        const marv_sim_fault *f = &s->f[k];
        if (f->kind == MARV_SIM_FK_STOP && f->from_s >= after_s && f->from_s < t) {
            t = f->from_s;
        }
    }
    return t;
}

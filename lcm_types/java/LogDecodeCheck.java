// LogDecodeCheck: decode an LCM log the way lcm-spy does and print every event as JSON.
//
//   java -cp lcm.jar:build/lcm_types/rig_lcm_types.jar:DIR LogDecodeCheck LOG
//
// Types are resolved exactly as lcm-spy resolves them: lcm.spy.LCMTypeDatabase scans the
// classpath (and $CLASSPATH) for classes with an LCM_FINGERPRINT field, each event's first 8
// bytes are looked up there, and the class is built with its DataInput constructor. So an
// event that decodes here is one lcm-spy shows decoded. tests/python/lcm_types/ uses it to
// check the Java classes against logs written by the Python tooling.
//
// Output (stdout), one JSON object per line:
//   {"types": N}                                  LCM types found on the classpath
//   {"event": n, "channel": "...", "utime": u, "fingerprint": "hex16", "class": "rig.x_t",
//    "fields": {...}}                             decoded event (public non-static fields)
//   {"event": n, ..., "class": null, "error": "..."}  no class for the fingerprint, or the
//                                                 decode failed / left bytes over
//   {"event": n, ..., "class": null, "self_test": true}   liblcm's untyped LCM_SELF_TEST
//                                                 message (lcm-logger records it on udpm)
//   {"events": E, "decoded": D, "self_test": S, "unknown": U, "errors": X,
//    "truncated_bytes": T}
// Exit status: 0 every event decoded (self-test messages aside) and the log ends on an event
// boundary; 1 some event was unknown or bad, or the log has a truncated tail; 2 usage or I/O
// error.

import java.io.ByteArrayOutputStream;
import java.io.DataInput;
import java.io.EOFException;
import java.io.File;
import java.io.IOException;
import java.io.PrintStream;
import java.lang.reflect.Array;
import java.lang.reflect.Field;
import java.lang.reflect.InvocationTargetException;
import java.lang.reflect.Modifier;
import java.nio.charset.StandardCharsets;

import lcm.lcm.LCMDataInputStream;
import lcm.lcm.LCMEncodable;
import lcm.logging.Log;
import lcm.spy.LCMTypeDatabase;

public final class LogDecodeCheck {
    private LogDecodeCheck() {}

    public static void main(String[] args) {
        if (args.length != 1) {
            System.err.println("usage: LogDecodeCheck LOG");
            System.exit(2);
        }
        try {
            System.exit(run(args[0]));
        } catch (IOException ex) {
            System.err.println("LogDecodeCheck: " + args[0] + ": " + ex);
            System.exit(2);
        }
    }

    private static int run(String path) throws IOException {
        if (!new File(path).isFile()) {
            throw new IOException("no such file");
        }
        // LCMTypeDatabase (and ClassDiscoverer under it) report on stdout; keep stdout for
        // our JSON and pass their messages on to stderr, except the ones about classes of
        // lcm-spy's own jars that cannot load without a GUI toolkit (lcm-spy prints those too).
        PrintStream out = System.out;
        ByteArrayOutputStream scan = new ByteArrayOutputStream();
        System.setOut(new PrintStream(scan, true, StandardCharsets.UTF_8));
        LCMTypeDatabase db;
        try {
            db = new LCMTypeDatabase();
        } finally {
            System.setOut(out);
        }
        System.err.print(scanMessages(scan.toString(StandardCharsets.UTF_8)));
        out.println("{\"types\": " + countTypes(db) + "}");
        System.setOut(System.err); // Log.readNext reports skipped bad events on stdout

        Log log = new Log(path, "r");
        long events = 0, decoded = 0, unknown = 0, errors = 0, selfTest = 0;
        double endFraction = 0.0;
        while (true) {
            Log.Event ev;
            try {
                ev = log.readNext();
            } catch (EOFException eof) {
                break;
            }
            events++;
            endFraction = log.getPositionFraction();
            StringBuilder sb = new StringBuilder();
            sb.append("{\"event\": ").append(ev.eventNumber);
            sb.append(", \"channel\": ");
            string(sb, ev.channel);
            sb.append(", \"utime\": ").append(ev.utime);
            long fp = -1;
            if (ev.data.length >= 8) {
                fp = new LCMDataInputStream(ev.data).readLong();
            }
            sb.append(", \"fingerprint\": \"").append(String.format("%016x", fp)).append('"');
            Class<?> cls = db.getClassByFingerprint(fp);
            if (cls == null && ev.channel.equals(SELF_TEST_CHANNEL)) {
                selfTest++; // liblcm's udpm self-test message: untyped, lcm-logger records it
                sb.append(", \"class\": null, \"self_test\": true}");
                out.println(sb);
                continue;
            }
            if (cls == null) {
                unknown++;
                sb.append(", \"class\": null, \"error\": \"no LCM type with this fingerprint\"}");
                out.println(sb);
                continue;
            }
            sb.append(", \"class\": ");
            string(sb, cls.getName());
            try {
                LCMDataInputStream dins = new LCMDataInputStream(ev.data);
                Object msg = cls.getConstructor(DataInput.class).newInstance(dins);
                int left = dins.available();
                if (left != 0) {
                    throw new IOException(left + " bytes left over after decoding");
                }
                sb.append(", \"fields\": ");
                value(sb, msg);
                decoded++;
            } catch (InvocationTargetException ex) {
                errors++;
                sb.append(", \"error\": ");
                string(sb, "decode failed: " + ex.getCause());
            } catch (ReflectiveOperationException | IOException ex) {
                errors++;
                sb.append(", \"error\": ");
                string(sb, "decode failed: " + ex);
            }
            sb.append('}');
            out.println(sb);
        }
        long length = new File(path).length();
        long truncated = events == 0 ? length : Math.round((1.0 - endFraction) * length);
        log.close();
        out.println("{\"events\": " + events + ", \"decoded\": " + decoded + ", \"self_test\": "
                + selfTest + ", \"unknown\": " + unknown + ", \"errors\": " + errors
                + ", \"truncated_bytes\": " + truncated + "}");
        out.flush();
        return (unknown == 0 && errors == 0 && truncated == 0) ? 0 : 1;
    }

    private static final String SELF_TEST_CHANNEL = "LCM_SELF_TEST";

    private static final String[] LCM_SPY_JARS = {
        "/lcm.jar", "/jchart2d-3.2.2.jar", "/xmlgraphics-commons-1.3.1.jar", "/jide-oss-2.9.7.jar"
    };

    /** The scan's messages without ClassDiscoverer's three-line reports about LCM_SPY_JARS. */
    private static String scanMessages(String text) {
        StringBuilder kept = new StringBuilder();
        String[] lines = text.split("\n", -1);
        for (int i = 0; i < lines.length; i++) {
            String line = lines[i];
            if (line.startsWith("ClassDiscoverer: ") && i + 2 < lines.length) {
                String jar = lines[i + 1].trim();
                boolean own = false;
                for (String j : LCM_SPY_JARS) {
                    own |= jar.startsWith("jar: ") && jar.endsWith(j);
                }
                if (own) {
                    i += 2;
                    continue;
                }
            }
            if (!line.isEmpty()) {
                kept.append(line).append('\n');
            }
        }
        return kept.toString();
    }

    private static int countTypes(LCMTypeDatabase db) {
        // LCMTypeDatabase has no size accessor; read its package-private fingerprint map.
        try {
            Field f = LCMTypeDatabase.class.getDeclaredField("classes");
            f.setAccessible(true);
            return ((java.util.Map<?, ?>) f.get(db)).size();
        } catch (ReflectiveOperationException | RuntimeException ex) {
            return -1;
        }
    }

    private static void value(StringBuilder sb, Object v) throws IllegalAccessException {
        if (v == null) {
            sb.append("null");
        } else if (v instanceof String) {
            string(sb, (String) v);
        } else if (v instanceof Boolean || v instanceof Byte || v instanceof Short
                || v instanceof Integer || v instanceof Long) {
            sb.append(v);
        } else if (v instanceof Double || v instanceof Float) {
            // Double.toString round-trips exactly; NaN/Infinity as Python's json reads them.
            sb.append(Double.toString(((Number) v).doubleValue()));
        } else if (v.getClass().isArray()) {
            sb.append('[');
            int n = Array.getLength(v);
            for (int i = 0; i < n; i++) {
                if (i > 0) {
                    sb.append(", ");
                }
                value(sb, Array.get(v, i));
            }
            sb.append(']');
        } else if (v instanceof LCMEncodable) {
            sb.append('{');
            boolean first = true;
            for (Field f : v.getClass().getFields()) {
                if (Modifier.isStatic(f.getModifiers())) {
                    continue;
                }
                if (!first) {
                    sb.append(", ");
                }
                first = false;
                string(sb, f.getName());
                sb.append(": ");
                value(sb, f.get(v));
            }
            sb.append('}');
        } else {
            throw new IllegalArgumentException("unexpected field type " + v.getClass());
        }
    }

    private static void string(StringBuilder sb, String s) {
        sb.append('"');
        for (int i = 0; i < s.length(); i++) {
            char c = s.charAt(i);
            if (c == '"' || c == '\\') {
                sb.append('\\').append(c);
            } else if (c < 0x20 || c > 0x7e) {
                sb.append(String.format("\\u%04x", (int) c));
            } else {
                sb.append(c);
            }
        }
        sb.append('"');
    }
}

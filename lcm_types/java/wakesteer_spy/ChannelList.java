package wakesteer_spy;

import java.io.DataInput;
import java.io.PrintStream;
import java.nio.ByteBuffer;
import java.util.Arrays;
import java.util.Map;
import java.util.TreeMap;

import lcm.lcm.LCM;
import lcm.lcm.LCMDataInputStream;
import lcm.lcm.LCMDataOutputStream;
import lcm.lcm.LCMEncodable;
import lcm.lcm.LCMSubscriber;
import lcm.spy.LCMTypeDatabase;

/**
 * lcm-spy's decoding without its window: listens to every channel of an LCM URL for a while and
 * prints one JSON line per channel (messages, the type found, how many decoded). The type is looked
 * up and decoded the way lcm-spy does it (lcm.spy.LCMTypeDatabase over the CLASSPATH, the class's
 * DataInput constructor), so what decodes here decodes in lcm-spy. "Decoded" is strict: the object,
 * encoded again, gives the message's bytes exactly.
 *
 * usage: java -cp lcm.jar:wakesteer_msgs.jar wakesteer_spy.ChannelList URL SECONDS
 */
public final class ChannelList implements LCMSubscriber {
    private static final class Channel {
        long messages, decoded, failed, fingerprint, signed;
        String type;      // null: no class on the CLASSPATH has this fingerprint
        String lastError;
    }

    private final LCMTypeDatabase types;
    private final Map<String, Channel> channels = new TreeMap<>();

    private ChannelList(LCMTypeDatabase types) { this.types = types; }

    // A signed message ends in the 32-byte trailer of wakesteer/signing.h ("WSG1", sender, stamp,
    // MAC): the listing has no key, so it counts and takes off the trailer, and decodes the rest.
    private static final int TRAILER_BYTES = 32;

    private static boolean signed(byte[] b) {
        int t = b.length - TRAILER_BYTES;
        return t >= 8 && b[t] == 'W' && b[t + 1] == 'S' && b[t + 2] == 'G' && b[t + 3] == '1';
    }

    @Override
    public synchronized void messageReceived(LCM lcm, String name, LCMDataInputStream ins) {
        Channel c = channels.computeIfAbsent(name, k -> new Channel());
        c.messages++;
        byte[] bytes = Arrays.copyOfRange(ins.getBuffer(), ins.getBufferOffset(),
                                          ins.getBufferOffset() + ins.available());
        if (signed(bytes)) {
            c.signed++;
            bytes = Arrays.copyOf(bytes, bytes.length - TRAILER_BYTES);
        }
        if (bytes.length < 8) { c.failed++; c.lastError = "shorter than a fingerprint"; return; }
        c.fingerprint = ByteBuffer.wrap(bytes).getLong();  // big-endian, as LCM writes it
        Class<?> cls = types.getClassByFingerprint(c.fingerprint);
        if (cls == null) { c.type = null; return; }
        c.type = cls.getName();
        try {
            LCMEncodable msg = (LCMEncodable) cls.getConstructor(DataInput.class)
                                                  .newInstance(new LCMDataInputStream(bytes));
            LCMDataOutputStream out = new LCMDataOutputStream(bytes.length);
            msg.encode(out);
            if (Arrays.equals(out.toByteArray(), bytes)) {
                c.decoded++;
            } else {
                c.failed++;
                c.lastError = "re-encoded bytes differ";
            }
        } catch (ReflectiveOperationException | java.io.IOException | RuntimeException e) {
            c.failed++;
            c.lastError = String.valueOf(e.getCause() != null ? e.getCause() : e);
        }
    }

    private static String quote(String s) {
        if (s == null) return "null";
        StringBuilder b = new StringBuilder("\"");
        for (char ch : s.toCharArray()) {  // a channel name may hold any byte
            if (ch == '"' || ch == '\\') b.append('\\').append(ch);
            else if (ch < 0x20) b.append(String.format("\\u%04x", (int) ch));
            else b.append(ch);
        }
        return b.append('"').toString();
    }

    /** Prints the channels; false when nothing was heard. */
    private synchronized boolean print(PrintStream out) {
        for (Map.Entry<String, Channel> e : channels.entrySet()) {
            Channel c = e.getValue();
            out.printf("{\"channel\": %s, \"messages\": %d, \"type\": %s, \"fingerprint\": \"%016x\", "
                       + "\"decoded\": %d, \"failed\": %d, \"signed\": %d, \"error\": %s}%n", quote(e.getKey()),
                       c.messages, quote(c.type), c.fingerprint, c.decoded, c.failed, c.signed, quote(c.lastError));
        }
        out.flush();
        return !channels.isEmpty();
    }

    public static void main(String[] args) throws Exception {
        if (args.length != 2) {
            System.err.println("usage: wakesteer_spy.ChannelList URL SECONDS");
            System.exit(2);
        }
        double seconds = Double.parseDouble(args[1]);
        PrintStream stdout = System.out;
        System.setOut(System.err);  // LCMTypeDatabase and LCM print their notes on stdout
        LCMTypeDatabase types = new LCMTypeDatabase();
        ChannelList list = new ChannelList(types);
        LCM lcm = new LCM(args[0]);
        lcm.subscribeAll(list);
        Thread.sleep((long) (seconds * 1000.0));
        boolean heard = list.print(stdout);
        if (!heard) System.err.println("ChannelList: no message on " + args[0] + " in " + args[1] + " s");
        System.exit(heard ? 0 : 1);  // not lcm.close(): its reader thread then prints a "Socket closed" exception
    }
}

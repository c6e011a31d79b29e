// Helper of `tools/marv spy --check` and its tests (compiled on demand by marvtools/spy.py).
//
//   java -cp probe:marv_lcm_types.jar:lcm.jar MarvSpyProbe fingerprints marv.state_t ...
//       prints "FP <class> <16 hex digits>" per class: the static final LCM_FINGERPRINT read
//       by reflection, as lcm-spy's LCMTypeDatabase reads it.
//   java -cp probe:<lcm-spy's classpath>:marv_lcm_types.jar MarvSpyProbe spy <lcm-url>
//       starts the real lcm-spy (lcm.spy.Spy) in this JVM, prints READY, then obeys stdin:
//         DUMP        prints "ROW <channel>\t<type>\t<messages>\t<undecodable>" per row of
//                     lcm-spy's channel table, then "END"
//         OPEN <row>  double-clicks that row (opens the message viewer, as a user does)
//         SHOT <png>  saves a screenshot of the whole screen, then prints "SHOT done"
//         QUIT        exits
import java.awt.Component;
import java.awt.Container;
import java.awt.Frame;
import java.awt.Point;
import java.awt.Rectangle;
import java.awt.Robot;
import java.awt.Toolkit;
import java.awt.event.InputEvent;
import java.awt.image.BufferedImage;
import java.io.BufferedReader;
import java.io.File;
import java.io.InputStreamReader;
import java.util.ArrayList;
import java.util.List;
import javax.imageio.ImageIO;
import javax.swing.JTable;
import javax.swing.SwingUtilities;

public class MarvSpyProbe {
    public static void main(String[] args) throws Exception {
        if (args.length >= 1 && args[0].equals("fingerprints")) {
            for (int i = 1; i < args.length; i++) {
                Class<?> cls = Class.forName(args[i]);
                long fp = cls.getField("LCM_FINGERPRINT").getLong(null);
                System.out.printf("FP %s %016x%n", args[i], fp);
            }
            return;
        }
        if (args.length == 2 && args[0].equals("spy")) {
            spy(args[1]);
            return;
        }
        System.err.println("usage: MarvSpyProbe fingerprints CLASS... | spy LCM_URL");
        System.exit(2);
    }

    static JTable findTable(Component c) {
        if (c instanceof JTable) return (JTable) c;
        if (c instanceof Container) {
            for (Component child : ((Container) c).getComponents()) {
                JTable t = findTable(child);
                if (t != null) return t;
            }
        }
        return null;
    }

    static JTable spyTable() {
        for (Frame f : Frame.getFrames()) {
            if (f.isVisible() && f.getTitle().startsWith("LCM Spy")) {
                JTable t = findTable(f);
                if (t != null) return t;
            }
        }
        return null;
    }

    static void spy(String url) throws Exception {
        lcm.spy.Spy.main(new String[] {"--lcm-url", url});
        System.out.println("READY");
        System.out.flush();
        BufferedReader in = new BufferedReader(new InputStreamReader(System.in));
        String line;
        while ((line = in.readLine()) != null) {
            if (line.equals("DUMP")) {
                final List<String> rows = new ArrayList<>();
                SwingUtilities.invokeAndWait(() -> {
                    JTable t = spyTable();
                    if (t == null) return;
                    for (int r = 0; r < t.getRowCount(); r++) {
                        StringBuilder sb = new StringBuilder("ROW ");
                        int[] cols = {0, 1, 2, 7};
                        for (int k = 0; k < cols.length; k++) {
                            if (k > 0) sb.append('\t');
                            Object v = t.getValueAt(r, cols[k]);
                            sb.append(v == null ? "" : v.toString().trim());
                        }
                        rows.add(sb.toString());
                    }
                });
                for (String r : rows) System.out.println(r);
                System.out.println("END");
            } else if (line.startsWith("OPEN ")) {
                final int row = Integer.parseInt(line.substring(5).trim());
                final Point[] at = new Point[1];
                SwingUtilities.invokeAndWait(() -> {
                    JTable t = spyTable();
                    if (t == null || row >= t.getRowCount()) return;
                    Rectangle cell = t.getCellRect(row, 0, true);
                    Point p = new Point(cell.x + cell.width / 2, cell.y + cell.height / 2);
                    SwingUtilities.convertPointToScreen(p, t);
                    at[0] = p;
                });
                if (at[0] != null) {
                    Robot robot = new Robot();
                    robot.mouseMove(at[0].x, at[0].y);
                    robot.delay(100);
                    robot.mousePress(InputEvent.BUTTON1_DOWN_MASK);
                    robot.mouseRelease(InputEvent.BUTTON1_DOWN_MASK);
                    robot.delay(40);
                    robot.mousePress(InputEvent.BUTTON1_DOWN_MASK);
                    robot.mouseRelease(InputEvent.BUTTON1_DOWN_MASK);
                    robot.waitForIdle();
                }
                if (at[0] != null) {
                    // no window manager under Xvfb: put the viewer beside the channel table
                    Thread.sleep(800);
                    SwingUtilities.invokeAndWait(() -> {
                        Frame main = null;
                        for (Frame f : Frame.getFrames())
                            if (f.isVisible() && f.getTitle().startsWith("LCM Spy")) main = f;
                        if (main == null) return;
                        int x = main.getX() + main.getWidth() + 8;
                        int w = Math.max(300, Toolkit.getDefaultToolkit().getScreenSize().width - x);
                        for (Frame f : Frame.getFrames())
                            if (f.isVisible() && f != main) {
                                f.setLocation(x, 0);
                                f.setSize(w, main.getHeight());
                            }
                    });
                }
                System.out.println(at[0] != null ? "OPEN done" : "OPEN no such row");
            } else if (line.startsWith("SHOT ")) {
                Robot robot = new Robot();
                Rectangle screen = new Rectangle(Toolkit.getDefaultToolkit().getScreenSize());
                BufferedImage img = robot.createScreenCapture(screen);
                ImageIO.write(img, "png", new File(line.substring(5).trim()));
                System.out.println("SHOT done");
            } else if (line.equals("QUIT")) {
                break;
            }
            System.out.flush();
        }
        System.exit(0);
    }
}

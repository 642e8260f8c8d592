// The viewer page's script (docs/viewer.md): decodes the embedded data (JSON with base64 typed
// arrays, see libcore/src/view/view_page.cpp), draws the panes and keeps them on one chainage
// cursor. Every value a pane computes for the cursor is also written into #state's data-*
// attributes, which the browser tests read (tests/e2e/test_viewer.cpp).
(function () {
  'use strict';
  var state = document.getElementById('state');
  function set(name, value) { state.setAttribute('data-' + name, String(value)); }
  // The opening's steps, in ms from the start of navigation: data-t-<step>-ms and a
  // performance.mark('pipescan-<step>') each (tests/bench/pipeline_viewer.sh reads them).
  function mark(step) { performance.mark('pipescan-' + step); set('t-' + step + '-ms', Math.round(performance.now())); }
  mark('script');
  var D = JSON.parse(document.getElementById('pipescan-data').textContent);
  mark('parsed');
  function $(id) { return document.getElementById(id); }
  function dec(b64, T) {
    if (b64 === null || b64 === undefined) return null;
    var u;
    if (typeof Uint8Array.fromBase64 === 'function') {
      u = Uint8Array.fromBase64(b64);  // native (Chromium 140+, Firefox 133+): the opening's largest step
    } else {
      var s = atob(b64);
      u = new Uint8Array(s.length);
      for (var i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
    }
    return new T(u.buffer, u.byteOffset, u.byteLength / T.BYTES_PER_ELEMENT);
  }
  // The profiles (int16, rings x rays) decoded in chunks of CHUNK rings when a pane first reads
  // one of their rings: opening a 100 m page decodes the few metres around the cursor. A chunk
  // of a multiple of 3 rings starts at a whole base64 quantum (4 characters per 3 bytes).
  var CHUNK = 300;
  function lazyRows(b64, n, rays) {
    var v = new Int16Array(n * rays), bytes = new Uint8Array(v.buffer), done = new Uint8Array(Math.ceil(n / CHUNK));
    var native = typeof Uint8Array.prototype.setFromBase64 === 'function';
    v.need = function (ring) {
      var k = (ring / CHUNK) | 0;
      if (done[k] || ring < 0 || ring >= n) return;
      done[k] = 1;
      var b0 = k * CHUNK * rays * 2, b1 = Math.min(n, (k + 1) * CHUNK) * rays * 2, part = b64.slice(b0 / 3 * 4, Math.ceil(b1 / 3) * 4);
      if (native) { bytes.subarray(b0, b1).setFromBase64(part); return; }
      var s = atob(part);
      for (var i = 0; i < b1 - b0; i++) bytes[b0 + i] = s.charCodeAt(i);
    };
    return v;
  }
  function esc(t) {
    return String(t).replace(/[&<>"']/g, function (c) {
      return { '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' }[c];
    });
  }
  function fx(v, d) { return (v === null || v === undefined || !isFinite(v)) ? 'n/a' : Number(v).toFixed(d); }
  var NO_RAY = -32768, STEP_MM = 0.01, DEG = Math.PI / 180;

  // ---- data
  function scanOf(S) {
    var r = S.rings, p = S.profiles, m = S.mesh;
    return {
      meta: S.meta, range: S.range_mm, pose: S.pose_source, n: r.n,
      ch: dec(r.chainage_m, Float64Array), t: dec(r.t_s, Float64Array), frame: dec(r.frame, Int32Array),
      fit: dec(r.fit_radius_mm, Float32Array), dmin: dec(r.d_min_mm, Float32Array), dmax: dec(r.d_max_mm, Float32Array),
      oval: dec(r.ovality_pct, Float32Array), std: dec(r.chainage_std_m, Float32Array),
      rays: p.rays, clock: dec(p.clock_deg, Float32Array), dev: lazyRows(p.deviation, r.n, p.rays),
      mesh: { rows: m.rows, cols: m.columns, ch: dec(m.chainage_m, Float32Array), r: dec(m.radius_mm, Float32Array),
              dev: dec(m.deviation_mm, Float32Array) }
    };
  }
  var A = scanOf(D);
  var C = D.compare;
  var B = C && C.have_other ? scanOf(C.other) : null;
  var TR = D.trajectory ? { t: dec(D.trajectory.t_s, Float64Array), ch: dec(D.trajectory.chainage_m, Float64Array),
                            sd: dec(D.trajectory.std_m, Float32Array), src: dec(D.trajectory.source, Uint8Array),
                            names: D.trajectory.source_names } : null;
  var DEFECTS = (D.defects && D.defects.defects) || [], UNMEASURED = (D.defects && D.defects.unmeasured) || [];
  var STILLS = D.stills || [];
  var TH = C && C.thickness && C.thickness.rows > 0 ? { rows: C.thickness.rows, cols: C.thickness.columns,
            c0: C.thickness.chainage0_m, step: C.thickness.step_mm / 1000, v: dec(C.thickness.cells, Int16Array) } : null;
  mark('decoded');
  var R_NOM = A.meta.nominal_diameter_mm / 2;
  var CH0 = A.ch[0], CH1 = A.ch[A.n - 1];
  // Ring spacing (median of the moving steps): a heat-map column farther than this from any ring is unmeasured.
  var GAP_M = (function () {
    var d = [];
    for (var i = 1; i < A.n; i++) if (A.ch[i] - A.ch[i - 1] > 1e-5) d.push(A.ch[i] - A.ch[i - 1]);
    d.sort(function (a, b) { return a - b; });
    return Math.max(0.01, 3 * (d.length ? d[d.length >> 1] : 0.005));
  })();

  // Index of the value nearest x in an ascending array (ties: the lower).
  function nearest(arr, n, x) {
    var lo = 0, hi = n - 1;
    if (n === 0) return -1;
    while (hi - lo > 1) { var mid = (lo + hi) >> 1; if (arr[mid] < x) lo = mid; else hi = mid; }
    return (Math.abs(arr[hi] - x) < Math.abs(arr[lo] - x)) ? hi : lo;
  }
  function devAt(S, ring, b) { S.dev.need(ring); var v = S.dev[ring * S.rays + b]; return v === NO_RAY ? NaN : v * STEP_MM; }
  function binOfClock(S, deg) { return Math.min(S.rays - 1, Math.floor((((deg % 360) + 360) % 360) / 360 * S.rays)); }

  // ---- colour scales
  function diverging(v, range) {  // blue (inward) - white - red (outward); grey: no data
    if (!isFinite(v)) return [150, 150, 150];
    var t = Math.max(-1, Math.min(1, v / range));
    if (t < 0) return [Math.round(255 * (1 + t)), Math.round(255 * (1 + 0.6 * t)), 255];
    return [255, Math.round(255 * (1 - 0.7 * t)), Math.round(255 * (1 - t))];
  }
  // diverging() per stored deviation step (int16, 0.01 mm), as RGBA pixels for a Uint32Array
  // view of an ImageData: the same colours at a table look-up per pixel.
  var tables = {};
  function colourTable(range) {
    if (tables[range]) return tables[range];
    var K = Math.ceil(range / STEP_MM) + 1, lut = new Uint32Array(2 * K + 2), b = new Uint8Array(lut.buffer);
    for (var i = 0; i <= 2 * K + 1; i++) {
      var c = diverging(i <= 2 * K ? (i - K) * STEP_MM : NaN, range);
      b[4 * i] = c[0]; b[4 * i + 1] = c[1]; b[4 * i + 2] = c[2]; b[4 * i + 3] = 255;
    }
    var grey = lut[2 * K + 1];
    return (tables[range] = { grey: grey, of: function (raw) {
      return raw === NO_RAY ? grey : lut[(raw < -K ? -K : raw > K ? K : raw) + K];
    } });
  }
  function thicknessColour(v, spec) {  // under spec: red; at spec: white; thicker: green
    if (!isFinite(v)) return [150, 150, 150];
    var t = Math.max(-1, Math.min(1, (v - spec) / Math.max(0.5, spec)));
    if (t < 0) return [255, Math.round(255 * (1 + t)), Math.round(255 * (1 + t))];
    return [Math.round(255 * (1 - 0.8 * t)), Math.round(255 * (1 - 0.3 * t)), Math.round(255 * (1 - 0.8 * t))];
  }

  // ---- state
  var S = { cur: CH0, ring: 0, view: 'inside', span: Math.min(2, Math.max(0.05, CH1 - CH0)), fly: false,
            defect: null, az: 0, el: 0 };
  var spec = C && C.summary && C.summary.spec ? C.summary.spec.min_thickness_mm : 0;

  // ---- header
  (function header() {
    var m = A.meta;
    $('title').textContent = 'Pipe ' + m.pipe_id + ' \u00b7 ' + m.date + ' \u00b7 ' + m.stage;
    $('subtitle').textContent = 'DN ' + m.nominal_diameter_mm + ' mm, chainage ' + fx(CH0, 3) + ' \u2013 ' + fx(CH1, 3) +
      ' m, ' + A.n + ' rings, ' + DEFECTS.length + ' defects' + (m.liner ? ', liner ' + m.liner : '') +
      (C ? ', pre/post with the ' + C.summary.other.stage + ' scan of ' + C.summary.other.date : '');
    set('compare', C ? 1 : 0);
  })();

  // ---- cross-section
  // Least squares r(clock) = c0 + a1 cos + b1 sin + a2 cos2 + b2 sin2 over the valid bins: the
  // second harmonic is the ellipse about the axis (the first is the axis offset, dropped).
  function ellipseFit(S, ring) {
    var M = [], y = [], i, j, k;
    for (i = 0; i < 5; i++) { M.push([0, 0, 0, 0, 0]); y.push(0); }
    var used = 0;
    for (var b = 0; b < S.rays; b++) {
      var d = devAt(S, ring, b);
      if (!isFinite(d)) continue;
      var a = S.clock[b] * DEG, f = [1, Math.cos(a), Math.sin(a), Math.cos(2 * a), Math.sin(2 * a)];
      var r = S.fit[ring] + d;
      for (i = 0; i < 5; i++) { y[i] += f[i] * r; for (j = 0; j < 5; j++) M[i][j] += f[i] * f[j]; }
      used++;
    }
    if (used < 10) return null;
    for (i = 0; i < 5; i++) {  // Gauss-Jordan with partial pivoting
      var p = i;
      for (k = i + 1; k < 5; k++) if (Math.abs(M[k][i]) > Math.abs(M[p][i])) p = k;
      var tm = M[i]; M[i] = M[p]; M[p] = tm; var ty = y[i]; y[i] = y[p]; y[p] = ty;
      if (Math.abs(M[i][i]) < 1e-12) return null;
      for (k = 0; k < 5; k++) if (k !== i) {
        var q = M[k][i] / M[i][i];
        for (j = i; j < 5; j++) M[k][j] -= q * M[i][j];
        y[k] -= q * y[i];
      }
    }
    var c = y.map(function (v, idx) { return v / M[idx][idx]; });
    var amp = Math.hypot(c[3], c[4]);
    return { c0: c[0], a2: c[3], b2: c[4], major: c[0] + amp, minor: c[0] - amp,
             major_clock: ((0.5 * Math.atan2(c[4], c[3]) / DEG) + 360) % 180, ovality_pct: 100 * 2 * amp / c[0] };
  }
  function diameterAt(S, ring, clockDeg) {  // two opposite sectors of +-3 bins, mean radius each
    function rad(deg) {
      var b0 = binOfClock(S, deg), sum = 0, n = 0;
      for (var k = -3; k <= 3; k++) {
        var d = devAt(S, ring, (b0 + k + S.rays) % S.rays);
        if (isFinite(d)) { sum += S.fit[ring] + d; n++; }
      }
      return n ? sum / n : NaN;
    }
    return rad(clockDeg) + rad(clockDeg + 180);
  }
  var EXAGGERATE = 5;
  function drawSection() {
    var cv = $('xs'), g = cv.getContext('2d'), W = cv.width, H = cv.height, cx = W / 2, cy = H / 2;
    var scale = 0.36 * W / R_NOM;
    function pt(rmm, deg) {  // looking toward increasing chainage: 12 o'clock up, 3 o'clock right
      var rr = (R_NOM + EXAGGERATE * (rmm - R_NOM)) * scale;
      return [cx + rr * Math.sin(deg * DEG), cy - rr * Math.cos(deg * DEG)];
    }
    g.clearRect(0, 0, W, H);
    g.fillStyle = '#fff'; g.fillRect(0, 0, W, H);
    g.setLineDash([4, 4]); g.strokeStyle = '#888'; g.lineWidth = 1;
    g.beginPath(); g.arc(cx, cy, R_NOM * scale, 0, 2 * Math.PI); g.stroke(); g.setLineDash([]);
    g.fillStyle = '#555'; g.font = '11px sans-serif'; g.textAlign = 'center';
    g.fillText('12', cx, 12); g.fillText('6', cx, H - 3); g.fillText('3', W - 8, cy + 4); g.fillText('9', 8, cy + 4);
    var ring = S.ring, el = ellipseFit(A, ring);
    if (el) {
      g.strokeStyle = '#2a9d3a'; g.lineWidth = 1.5; g.beginPath();
      for (var a = 0; a <= 360; a += 2) {
        var re = el.c0 + el.a2 * Math.cos(2 * a * DEG) + el.b2 * Math.sin(2 * a * DEG), q = pt(re, a);
        if (a === 0) g.moveTo(q[0], q[1]); else g.lineTo(q[0], q[1]);
      }
      g.stroke();
    }
    // Measured profile; unmeasured sectors as a red dotted arc on the nominal circle.
    var peak = { dev: 0, clock: NaN }, unmeasured = 0;
    function profile(Sc, ri, colour, width) {
      g.strokeStyle = colour; g.lineWidth = width; g.beginPath();
      var open = false;
      for (var b = 0; b <= Sc.rays; b++) {
        var bb = b % Sc.rays, d = devAt(Sc, ri, bb);
        if (!isFinite(d)) { open = false; continue; }
        var q = pt(Sc.fit[ri] + d, Sc.clock[bb]);
        if (!open) g.moveTo(q[0], q[1]); else g.lineTo(q[0], q[1]);
        open = true;
      }
      g.stroke();
    }
    profile(A, ring, '#111', 1.5);
    g.strokeStyle = '#d00'; g.lineWidth = 3; g.setLineDash([2, 3]);
    for (var b = 0; b < A.rays; b++) {
      var d = devAt(A, ring, b);
      if (!isFinite(d)) {
        unmeasured++;
        g.beginPath(); g.arc(cx, cy, R_NOM * scale, (A.clock[b] - 90) * DEG, (A.clock[b] - 90 + 360 / A.rays) * DEG);
        g.stroke();
      } else if (Math.abs(d) > Math.abs(peak.dev)) { peak.dev = d; peak.clock = A.clock[b]; }
    }
    g.setLineDash([]);
    var other = null;
    if (B) {
      other = nearest(B.ch, B.n, S.cur);
      if (other >= 0 && Math.abs(B.ch[other] - S.cur) <= GAP_M) profile(B, other, '#7b2cbf', 1); else other = null;
    }
    if (isFinite(peak.clock)) {
      var q = pt(A.fit[ring] + peak.dev, peak.clock);
      g.fillStyle = peak.dev > 0 ? '#d00' : '#00d'; g.beginPath(); g.arc(q[0], q[1], 4, 0, 2 * Math.PI); g.fill();
    }
    // The selected defect on this ring: the largest deviation of its sign inside its clock extent.
    var sel = S.defect === null ? null : DEFECTS.filter(function (x) { return x.id === S.defect; })[0], at = { dev: NaN, clock: NaN };
    if (sel) {
      var e = ext(sel), c0 = e.clock_start_deg, c1 = e.clock_end_deg, sign = sel.direction === 'inward' ? -1 : 1;
      for (var bi = 0; bi < A.rays; bi++) {
        var cl = A.clock[bi], inside = c1 >= c0 ? (cl >= c0 && cl <= c1) : (cl >= c0 || cl <= c1), dv = devAt(A, ring, bi);
        if (inside && isFinite(dv) && (!isFinite(at.dev) || sign * dv > sign * at.dev)) { at.dev = dv; at.clock = cl; }
      }
      if (isFinite(at.clock)) {
        var qs = pt(A.fit[ring] + at.dev, at.clock);
        g.strokeStyle = '#000'; g.lineWidth = 1.5; g.beginPath(); g.arc(qs[0], qs[1], 7, 0, 2 * Math.PI); g.stroke();
      }
    }
    set('xs-defect-clock-deg', fx(at.clock, 2)); set('xs-defect-dev-mm', fx(at.dev, 3));
    g.fillStyle = '#333'; g.textAlign = 'left';
    g.fillText('deviation \u00d7' + EXAGGERATE + ': measured (black), nominal (dashed), ellipse (green)' + (B ? ', other scan (purple)' : ''), 4, H - 16);
    var xd = diameterAt(A, ring, 90), yd = diameterAt(A, ring, 0);
    var rows = [['chainage', fx(A.ch[ring], 3) + ' m (ring of frame ' + A.frame[ring] + ')'],
      ['X diameter (3\u20139)', fx(xd, 1) + ' mm'], ['Y diameter (12\u20136)', fx(yd, 1) + ' mm'],
      ['ellipse', el ? fx(2 * el.major, 1) + ' \u00d7 ' + fx(2 * el.minor, 1) + ' mm, major axis at ' + fx(el.major_clock, 0) + '\u00b0' : 'n/a'],
      ['ovality (Dmax \u2212 Dmin) / Dmean', el ? fx(el.ovality_pct, 2) + ' % (ellipse), ' + fx(A.oval[ring], 2) + ' % (raycast)' : fx(A.oval[ring], 2) + ' %'],
      ['selected defect here', sel && isFinite(at.clock) ? 'defect ' + sel.id + ': ' + fx(at.dev, 2) + ' mm at ' + fx(at.clock, 1) + '\u00b0 (' + clockFace(at.clock) + ')' : 'none'],
      ['largest deviation', isFinite(peak.clock) ? fx(peak.dev, 2) + ' mm at ' + fx(peak.clock, 1) + '\u00b0 (' + clockFace(peak.clock) + ')' : 'n/a'],
      ['unmeasured', unmeasured ? fx(100 * unmeasured / A.rays, 1) + ' % of the ring' : 'none']];
    if (B && other !== null) rows.push(['other scan', 'ring of frame ' + B.frame[other] + ' at ' + fx(B.ch[other], 3) + ' m (synced)']);
    $('xs-info').innerHTML = rows.map(function (r) { return '<tr><th>' + esc(r[0]) + '</th><td>' + esc(r[1]) + '</td></tr>'; }).join('');
    set('xs-peak-clock-deg', fx(peak.clock, 2)); set('xs-peak-dev-mm', fx(peak.dev, 3));
    set('x-diameter-mm', fx(xd, 2)); set('y-diameter-mm', fx(yd, 2)); set('ovality-pct', el ? fx(el.ovality_pct, 3) : 'n/a');
    set('xs-unmeasured-bins', unmeasured);
  }
  function clockFace(deg) {
    var minutes = Math.round(((deg % 360) + 360) % 360 / 360 * 720), h = Math.floor(minutes / 60) % 12, m = minutes % 60;
    return (h === 0 ? 12 : h) + ':' + (m < 10 ? '0' : '') + m;
  }

  // ---- heat map (and the thickness map in pre/post mode)
  function windowOf() {
    var span = Math.min(S.span, Math.max(0.05, CH1 - CH0));
    var w0 = Math.max(CH0, Math.min(CH1 - span, S.cur - span / 2));
    if (CH1 - CH0 < span) w0 = CH0;
    return [w0, span];
  }
  // One scan's unrolled wall over the window [w0, w0 + span] onto a canvas (LEFT px of clock labels).
  function paintWall(cv, Sc, w0, span) {
    var g = cv.getContext('2d'), W = cv.width, H = cv.height, LEFT = 30, PW = W - LEFT, PH = H - 20;
    g.fillStyle = '#fff'; g.fillRect(0, 0, W, H);
    var img = g.createImageData(PW, PH), px = new Uint32Array(img.data.buffer), lut = colourTable(A.range);
    var bins = new Int32Array(PH);
    for (var y = 0; y < PH; y++) bins[y] = binOfClock(Sc, (y + 0.5) / PH * 360);
    for (var x = 0; x < PW; x++) {
      var c = w0 + (x + 0.5) / PW * span, k = nearest(Sc.ch, Sc.n, c);
      var far = k < 0 || Math.abs(Sc.ch[k] - c) > GAP_M, base = k * Sc.rays;
      if (!far) Sc.dev.need(k);
      for (y = 0; y < PH; y++) px[y * PW + x] = far ? lut.grey : lut.of(Sc.dev[base + bins[y]]);
    }
    g.putImageData(img, LEFT, 0);
    var xc = LEFT + (S.cur - w0) / span * PW;
    g.strokeStyle = '#000'; g.lineWidth = 1.5; g.beginPath(); g.moveTo(xc, 0); g.lineTo(xc, PH); g.stroke();
    g.fillStyle = '#333'; g.font = '10px sans-serif'; g.textAlign = 'right';
    [[0, '12'], [90, '3'], [180, '6'], [270, '9']].forEach(function (t) { g.fillText(t[1], LEFT - 4, t[0] / 360 * PH + 8); });
    return g;
  }
  function drawHeat() {
    var cv = $('heat'), W = cv.width, H = cv.height, LEFT = 30, PW = W - LEFT, PH = H - 20;
    var win = windowOf(), w0 = win[0], span = win[1];
    var g = paintWall(cv, A, w0, span);
    if (B) {
      paintWall($('heat-other'), B, w0, span);
      $('other-title').textContent = '(' + C.summary.other.stage + ' of ' + C.summary.other.date + ', moved by the alignment; same scale and window)';
    }
    function X(ch) { return LEFT + (ch - w0) / span * PW; }
    function Y(deg) { return deg / 360 * PH; }
    g.lineWidth = 1;
    UNMEASURED.forEach(function (u) {
      var e = u.extent || u; g.strokeStyle = '#555'; g.setLineDash([3, 3]);
      g.strokeRect(X(e.chainage_start_m), Y(e.clock_start_deg), X(e.chainage_end_m) - X(e.chainage_start_m), Y(e.clock_end_deg) - Y(e.clock_start_deg));
    });
    g.setLineDash([]);
    DEFECTS.forEach(function (d) {
      var e = d.extent || d; g.strokeStyle = d.id === S.defect ? '#000' : '#444'; g.lineWidth = d.id === S.defect ? 2 : 1;
      var x0 = X(e.chainage_start_m), x1 = X(e.chainage_end_m), y0 = Y(e.clock_start_deg), y1 = Y(e.clock_end_deg);
      if (y1 >= y0) g.strokeRect(x0, y0, x1 - x0, y1 - y0);
      else { g.strokeRect(x0, y0, x1 - x0, PH - y0); g.strokeRect(x0, 0, x1 - x0, y1); }  // across 12 o'clock
      g.fillStyle = '#000'; g.font = '10px sans-serif'; g.fillText(String(d.id), x0 + 2, (y1 >= y0 ? y0 : 0) + 10);
    });
    g.fillStyle = '#333'; g.font = '10px sans-serif'; g.textAlign = 'center';
    var tick = Math.pow(10, Math.floor(Math.log10(span / 4)));
    for (var tc = Math.ceil(w0 / tick) * tick; tc <= w0 + span; tc += tick) g.fillText(fx(tc, tick < 0.01 ? 3 : 2), X(tc), H - 6);
    $('heat-title').textContent = '(deviation \u00b1' + A.range + ' mm, blue inward, red outward, grey unmeasured; ' +
      fx(w0, 2) + '\u2013' + fx(w0 + span, 2) + ' m)';
    set('heat-window', fx(w0, 4) + ',' + fx(span, 4));
    if (TH) drawThickness(w0, span);
  }
  function drawThickness(w0, span) {
    var cv = $('thick'), g = cv.getContext('2d'), W = cv.width, H = cv.height, LEFT = 30, PW = W - LEFT, PH = H - 20;
    g.fillStyle = '#fff'; g.fillRect(0, 0, W, H);
    var img = g.createImageData(PW, PH), px = img.data;
    for (var x = 0; x < PW; x++) {
      var c = w0 + (x + 0.5) / PW * span, row = Math.round((c - TH.c0) / TH.step);
      for (var y = 0; y < PH; y++) {
        var v = NaN;
        if (row >= 0 && row < TH.rows) {
          var raw = TH.v[row * TH.cols + Math.min(TH.cols - 1, Math.floor((y + 0.5) / PH * TH.cols))];
          if (raw !== NO_RAY) v = raw * STEP_MM;
        }
        var col = thicknessColour(v, spec), o = 4 * (y * PW + x);
        px[o] = col[0]; px[o + 1] = col[1]; px[o + 2] = col[2]; px[o + 3] = 255;
      }
    }
    g.putImageData(img, LEFT, 0);
    var off = C.summary.offset_m || 0;
    (C.summary.thin_spots || []).forEach(function (t) {
      g.strokeStyle = '#000';
      g.strokeRect(LEFT + (t.chainage_start_m + off - w0) / span * PW, t.clock_start_deg / 360 * PH,
                   (t.chainage_end_m - t.chainage_start_m) / span * PW, (t.clock_end_deg - t.clock_start_deg) / 360 * PH);
    });
    var xc = LEFT + (S.cur - w0) / span * PW;
    g.strokeStyle = '#000'; g.beginPath(); g.moveTo(xc, 0); g.lineTo(xc, PH); g.stroke();
    g.fillStyle = '#333'; g.font = '10px sans-serif';
    g.fillText('liner thickness (' + (C.summary.quantity || 'a \u2212 b') + '): red under the ' + spec + ' mm spec, white at it, green thicker, grey not compared', LEFT + 4, H - 6);
  }

  // ---- stills
  function drawRing(canvas, img, w, h, ringB64) {
    canvas.width = w; canvas.height = h;
    var g = canvas.getContext('2d'); g.clearRect(0, 0, w, h);
    var pts = dec(ringB64, Float32Array);
    if (!pts || pts.length < 4) return;
    g.strokeStyle = 'rgba(255,220,0,0.9)'; g.lineWidth = 1; g.setLineDash([3, 4]); g.beginPath();
    for (var i = 0; i < pts.length; i += 2) { if (i === 0) g.moveTo(pts[i], pts[i + 1]); else g.lineTo(pts[i], pts[i + 1]); }
    g.closePath(); g.stroke();
  }
  var stillCh = new Float64Array(STILLS.map(function (s) { return s.chainage_m; }));
  function showStills() {
    var k = nearest(stillCh, STILLS.length, S.cur), s = k >= 0 ? STILLS[k] : null;
    [['ir', 'IR (left)'], ['rgb', 'RGB']].forEach(function (c) {
      var img = $('still-' + c[0]), cap = $('cap-' + c[0]), ov = $('ring-' + c[0]);
      if (!s || !s[c[0]]) {
        img.removeAttribute('src'); img.style.display = 'none'; ov.style.display = 'none';
        cap.textContent = c[1] + ': ' + (s ? 'no image for frame ' + s.frame : 'no frames embedded');
        set('still-' + c[0] + '-frame', 'none');
        return;
      }
      var uri = 'data:image/jpeg;base64,' + s[c[0]];
      if (img.getAttribute('src') !== uri) img.setAttribute('src', uri);
      img.style.display = ''; ov.style.display = '';
      img.width = s[c[0] + '_w']; img.height = s[c[0] + '_h'];
      drawRing(ov, img, s[c[0] + '_w'], s[c[0] + '_h'], s[c[0] + '_ring']);
      cap.textContent = c[1] + ', frame ' + s.frame + ', its ring at ' + fx(s.chainage_m, 3) + ' m (' +
        fx(1000 * (s.chainage_m - S.cur), 0) + ' mm from the cursor); dashed yellow: the ring measured there';
      set('still-' + c[0] + '-frame', s.frame);
    });
  }

  // ---- cursor information: pose source and its 1-sigma
  function poseAt(t) {
    if (!TR || TR.t.length === 0) return null;
    var n = TR.t.length, k = nearest(TR.t, n, t), lo = k, hi = k;
    if (TR.t[k] > t && k > 0) lo = k - 1; else if (TR.t[k] < t && k < n - 1) hi = k + 1;
    var f = hi === lo ? 0 : (t - TR.t[lo]) / (TR.t[hi] - TR.t[lo]);
    return { sd: TR.sd[lo] + f * (TR.sd[hi] - TR.sd[lo]), src: TR.names[TR.src[k]], ch: TR.ch[lo] + f * (TR.ch[hi] - TR.ch[lo]) };
  }
  function showInfo() {
    var r = S.ring, p = poseAt(A.t[r]), src, sd;
    if (p) { src = p.src + ' (fuseposes trajectory)'; sd = 1000 * p.sd; }
    else if (A.std && isFinite(A.std[r])) { src = (A.pose || 'pose file'); sd = 1000 * A.std[r]; }
    else { src = A.pose || 'encoder'; sd = NaN; }
    var rows = [['cursor', fx(S.cur, 3) + ' m'], ['ring', 'frame ' + A.frame[r] + ', t ' + fx(A.t[r], 3) + ' s, ring at ' + fx(A.ch[r], 3) + ' m'],
      ['pose source', src], ['chainage 1-sigma', isFinite(sd) ? fx(sd, 1) + ' mm' : 'n/a (no trajectory.csv)'],
      ['deep link', '#chainage=' + fx(S.cur, 3)]];
    $('cursor-info').innerHTML = rows.map(function (x) { return '<tr><th>' + esc(x[0]) + '</th><td>' + esc(x[1]) + '</td></tr>'; }).join('');
    set('pose-source', src); set('pose-sigma-mm', fx(sd, 2));
  }

  // ---- defect, unmeasured and compare lists
  function table(el, head, rows, onclick) {
    if (!rows.length) { el.innerHTML = '<p class="none">none</p>'; return; }
    el.innerHTML = '<table class="list"><tr>' + head.map(function (h) { return '<th>' + esc(h) + '</th>'; }).join('') + '</tr>' +
      rows.map(function (r) {
        return '<tr data-key="' + esc(r.key) + '"' + (r.attr || '') + (r.cls ? ' class="' + r.cls + '"' : '') + '>' +
          r.cells.map(function (c) { return '<td>' + esc(c) + '</td>'; }).join('') + '</tr>';
      }).join('') + '</table>';
    Array.prototype.forEach.call(el.querySelectorAll('tr[data-key]'), function (tr, i) {
      tr.addEventListener('click', function () { onclick(rows[i]); });
    });
  }
  function ext(d) { return d.extent || d; }
  function defectRows() {
    return DEFECTS.map(function (d) {
      var e = ext(d);
      return { key: d.id, attr: ' data-defect-id="' + esc(d.id) + '"', cls: d.severity, d: d,
        cells: [d.id, d.type, d.direction, d.severity, fx(e.chainage_start_m, 3) + '\u2013' + fx(e.chainage_end_m, 3),
                fx(d.peak_chainage_m, 3), fx(d.peak_clock_deg, 0) + '\u00b0 (' + (d.peak_clock || clockFace(d.peak_clock_deg)) + ')',
                fx(d.peak_mm, 2), fx(e.length_mm, 0), fx(e.arc_mm, 0), d.touches_unmeasured ? 'yes' : ''] };
    });
  }
  function selectDefect(id) {
    var d = DEFECTS.filter(function (x) { return String(x.id) === String(id); })[0];
    if (!d) return;
    S.defect = d.id;
    set('selected-defect', d.id);
    Array.prototype.forEach.call(document.querySelectorAll('tr[data-defect-id]'), function (tr) {
      tr.classList.toggle('selected', tr.getAttribute('data-defect-id') === String(d.id));
    });
    setCursor(isFinite(d.peak_chainage_m) ? d.peak_chainage_m : 0.5 * (ext(d).chainage_start_m + ext(d).chainage_end_m));
  }
  function lists() {
    table($('defects'), ['id', 'type', 'direction', 'severity', 'chainage (m)', 'peak at (m)', 'peak clock', 'peak (mm)',
      'length (mm)', 'width (mm)', 'edge unmeasured'], defectRows(), function (r) { selectDefect(r.d.id); });
    table($('unmeasured'), ['id', 'chainage (m)', 'clock (deg)', 'area (mm\u00b2)'], UNMEASURED.map(function (u) {
      var e = ext(u);
      return { key: u.id, u: e, cells: [u.id, fx(e.chainage_start_m, 3) + '\u2013' + fx(e.chainage_end_m, 3),
        fx(e.clock_start_deg, 0) + '\u2013' + fx(e.clock_end_deg, 0), fx(u.area_mm2, 0)] };
    }), function (r) { setCursor(0.5 * (r.u.chainage_start_m + r.u.chainage_end_m)); });
    if (!C) return;
    $('pane-compare').hidden = false;
    if (!B) { $('heat-other').hidden = true; $('other-head').hidden = true; }
    var s = C.summary, t = s.transform || {}, sp = s.spec || {}, off = s.offset_m || 0;
    $('compare-info').innerHTML = '<p>This scan is ' + esc(s.this_scan) + ' of the pair; the other: ' + esc(s.other.stage) + ' of ' +
      esc(s.other.date) + ' (pose source ' + esc(s.other.pose_source || 'n/a') + '), moved by ' + esc(fx(t.axial_shift_mm, 1)) + ' mm' +
      (s.windows ? ' (per window along the pipe: ' + esc(fx(s.windows.shift_min_mm, 1)) + ' to ' + esc(fx(s.windows.shift_max_mm, 1)) +
       ' mm over ' + esc(s.windows.accepted) + ' windows)' : '') + ' and ' +
      esc(fx(t.roll_deg, 2)) + '\u00b0 (' + esc((s.correlation || {}).verdict || '') + '). Spec: ' + esc(sp.min_thickness_mm) +
      ' mm, ' + (sp.pass ? 'pass' : 'fail') + '.' + (B ? '' : ' The other scan\u2019s rings were not readable: no synced cross-section.') + '</p>';
    var spots = s.thin_spots || [];
    set('thin-spots', spots.length);
    table($('thin-spots'), ['id', 'chainage (m)', 'clock (deg)', 'area (mm\u00b2)', 'min (mm)', 'mean (mm)'], spots.map(function (t) {
      return { key: t.id, t: t, cells: [t.id, fx(t.chainage_start_m + off, 3) + '\u2013' + fx(t.chainage_end_m + off, 3),
        fx(t.clock_start_deg, 0) + '\u2013' + fx(t.clock_end_deg, 0), fx(t.area_mm2, 0), fx(t.min_mm, 2), fx(t.mean_mm, 2)] };
    }), function (r) { setCursor(r.t.centre_chainage_m + off); });
    var changes = s.defect_changes || [];
    table($('defect-changes'), ['id', 'status', 'type', 'direction', 'centre (m)', 'clock', 'area change (mm\u00b2)',
      'height change (mm)', 'min difference (mm)'],
      changes.map(function (c) {
        return { key: c.id, c: c, cells: [c.id, c.status, c.type, c.direction, fx(c.centre_chainage_m + off, 3), c.centre_clock || '',
          fx(c.area_change_mm2, 0), fx(c.height_change_mm, 2), fx(c.min_difference_mm, 2)] };
      }), function (r) { setCursor(r.c.centre_chainage_m + off); });
  }

  // ---- 3-D
  var G = null;
  function build3d() {
    var host = $('view3d'), W = host.clientWidth || 520, H = host.clientHeight || 360;
    var renderer;
    try {
      renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
    } catch (e) {
      host.innerHTML = '<p class="none">WebGL is not available in this browser: ' + esc(e.message) + '</p>';
      set('gl', 'none');
      return;
    }
    renderer.setPixelRatio(1);
    renderer.setSize(W, H);
    renderer.setClearColor(0x20242a);
    host.appendChild(renderer.domElement);
    var scene = new THREE.Scene();
    var camera = new THREE.PerspectiveCamera(70, W / H, 0.005, VIEW_M);
    DEFECTS.forEach(function (d) {
      if (!isFinite(d.peak_chainage_m) || !isFinite(d.peak_clock_deg)) return;
      var a = d.peak_clock_deg * DEG, rr = (R_NOM + (d.peak_mm || 0)) / 1000 * 0.97;
      var s = new THREE.Mesh(new THREE.SphereBufferGeometry(R_NOM / 1000 * 0.05, 12, 8),
                             new THREE.MeshBasicMaterial({ color: d.direction === 'inward' ? 0x1040ff : 0xff2020 }));
      s.position.set(rr * Math.sin(a), rr * Math.cos(a), -d.peak_chainage_m);
      scene.add(s);
    });
    var cursorGeo = new THREE.BufferGeometry(), cursorPos = new Float32Array(3 * A.rays);
    cursorGeo.setAttribute('position', new THREE.BufferAttribute(cursorPos, 3));
    scene.add(new THREE.LineLoop(cursorGeo, new THREE.LineBasicMaterial({ color: 0xffe000 })));
    G = { renderer: renderer, scene: scene, camera: camera, cursorGeo: cursorGeo, cursorPos: cursorPos, W: W, H: H,
          sections: [], material: new THREE.MeshBasicMaterial({ vertexColors: THREE.VertexColors, side: THREE.DoubleSide }) };
    var drag = null;
    renderer.domElement.addEventListener('mousedown', function (e) { drag = [e.clientX, e.clientY, S.az, S.el]; });
    window.addEventListener('mouseup', function () { drag = null; });
    window.addEventListener('mousemove', function (e) {
      if (!drag) return;
      S.az = drag[2] + (e.clientX - drag[0]) * 0.01; S.el = Math.max(-1.2, Math.min(1.2, drag[3] + (e.clientY - drag[1]) * 0.01));
      render3d();
    });
    renderer.domElement.addEventListener('wheel', function (e) { e.preventDefault(); step(e.deltaY > 0 ? 0.05 : -0.05); }, { passive: false });
  }
  // The wall mesh in sections of SECTION_M, each built when the camera first comes within VIEW_M
  // of it (the camera's far plane: farther walls are not drawn): a 100 m page builds and draws
  // a few sections, not the whole pipe, and three.js culls the sections outside the view.
  var SECTION_M = 5, VIEW_M = 20;
  function meshSection(i0, i1) {  // rows i0..i1 (inclusive) as one THREE.Mesh
    var m = A.mesh, cols = m.cols, rows = i1 - i0 + 1;
    var pos = new Float32Array(rows * (cols + 1) * 3), col = new Float32Array(pos.length);
    var idx = new Uint32Array((rows - 1) * cols * 6), q = 0, i, j;
    for (i = 0; i < rows; i++)
      for (j = 0; j <= cols; j++) {
        var jj = j % cols, at = (i0 + i) * cols + jj, r = m.r[at], dv = m.dev[at], a = (jj + 0.5) / cols * 2 * Math.PI;
        var rr = (isFinite(r) ? r : R_NOM) / 1000, o = 3 * (i * (cols + 1) + j), c3 = diverging(isFinite(r) ? dv : NaN, A.range);
        pos[o] = rr * Math.sin(a); pos[o + 1] = rr * Math.cos(a); pos[o + 2] = -m.ch[i0 + i];
        col[o] = c3[0] / 255; col[o + 1] = c3[1] / 255; col[o + 2] = c3[2] / 255;
      }
    for (i = 0; i + 1 < rows; i++)
      for (j = 0; j < cols; j++) {
        var p0 = i * (cols + 1) + j, p1 = p0 + 1, p2 = p0 + cols + 1, p3 = p2 + 1;
        idx[q++] = p0; idx[q++] = p2; idx[q++] = p1; idx[q++] = p1; idx[q++] = p2; idx[q++] = p3;
      }
    var geo = new THREE.BufferGeometry();
    geo.setAttribute('position', new THREE.BufferAttribute(pos, 3));
    geo.setAttribute('color', new THREE.BufferAttribute(col, 3));
    geo.setIndex(new THREE.BufferAttribute(idx, 1));
    return new THREE.Mesh(geo, G.material);
  }
  function ensureSections(c) {
    var m = A.mesh;
    if (!G || m.rows < 2) return;
    var first = Math.floor((m.ch[0]) / SECTION_M), last = Math.floor(m.ch[m.rows - 1] / SECTION_M);
    for (var k = Math.max(first, Math.floor((c - VIEW_M) / SECTION_M)); k <= Math.min(last, Math.floor((c + VIEW_M) / SECTION_M)); k++) {
      if (G.sections[k - first]) continue;
      // Rows from the section's start to the first row of the next one (shared: no gap).
      var i0 = k === first ? 0 : nearestAbove(m.ch, m.rows, k * SECTION_M), i1 = k === last ? m.rows - 1 : nearestAbove(m.ch, m.rows, (k + 1) * SECTION_M);
      if (i1 > i0) { G.sections[k - first] = meshSection(i0, i1); G.scene.add(G.sections[k - first]); }
      else G.sections[k - first] = true;
    }
  }
  function nearestAbove(arr, n, x) {  // the first index with arr[i] >= x (n - 1 if none)
    var lo = 0, hi = n - 1;
    while (lo < hi) { var mid = (lo + hi) >> 1; if (arr[mid] < x) lo = mid + 1; else hi = mid; }
    return lo;
  }
  function render3d() {
    if (!G) return;
    var r = S.ring, R = R_NOM / 1000, c = S.cur;
    ensureSections(c);
    for (var b = 0; b < A.rays; b++) {
      var d = devAt(A, r, b), rr = (A.fit[r] + (isFinite(d) ? d : 0)) / 1000 * 0.995, a = A.clock[b] * DEG;
      G.cursorPos[3 * b] = rr * Math.sin(a); G.cursorPos[3 * b + 1] = rr * Math.cos(a); G.cursorPos[3 * b + 2] = -A.ch[r];
    }
    G.cursorGeo.attributes.position.needsUpdate = true;
    var cam = G.camera;
    if (S.view === 'inside') {  // on the axis behind the cursor, looking downstream at its ring
      cam.position.set(0, 0, -(c - 2.2 * R));
      cam.lookAt(Math.sin(S.az) * R * 2, Math.sin(S.el) * R * 2, -(c + 2 * R));
    } else {  // beside the pipe, looking at the cursor
      var dist = 5 * R, az = 0.9 + S.az, el = 0.35 + S.el;
      cam.position.set(dist * Math.cos(el) * Math.sin(az), dist * Math.sin(el), -c + dist * Math.cos(el) * Math.cos(az));
      cam.lookAt(0, 0, -c);
    }
    G.renderer.render(G.scene, cam);
    set('camera', [cam.position.x, cam.position.y, cam.position.z].map(function (v) { return fx(v, 3); }).join(','));
  }
  // Pixel variance of the drawn 3-D image (grey levels): 0 for a blank canvas.
  function glVariance() {
    if (!G) return 0;
    var gl = G.renderer.getContext(), w = G.renderer.domElement.width, h = G.renderer.domElement.height;
    var px = new Uint8Array(4 * w * h);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    var s = 0, s2 = 0, n = w * h;
    for (var i = 0; i < px.length; i += 4) { var v = (px[i] + px[i + 1] + px[i + 2]) / 3; s += v; s2 += v * v; }
    return s2 / n - (s / n) * (s / n);
  }

  // ---- the cursor
  // `ring`, when given, is the ring to show (stepping through rings of one chainage: a robot at rest).
  function setCursor(c, ring) {
    if (!isFinite(c)) return;
    S.cur = Math.max(CH0, Math.min(CH1, c));
    S.ring = ring === undefined ? nearest(A.ch, A.n, S.cur) : ring;
    drawHeat(); drawSection(); showStills(); showInfo(); render3d();
    set('chainage', fx(S.cur, 4)); set('ring-frame', A.frame[S.ring]); set('ring-chainage', fx(A.ch[S.ring], 4));
    set('view', S.view);
  }
  function step(dm) { setCursor(S.cur + dm); }
  function stepRing(k) { var r = Math.max(0, Math.min(A.n - 1, S.ring + k)); setCursor(A.ch[r], r); }
  function nextDefect(dir) {
    var list = DEFECTS.slice().sort(function (a, b) { return a.peak_chainage_m - b.peak_chainage_m; });
    var pick = null;
    for (var i = 0; i < list.length; i++) {
      var d = list[dir > 0 ? i : list.length - 1 - i];
      if (dir > 0 ? d.peak_chainage_m > S.cur + 1e-6 : d.peak_chainage_m < S.cur - 1e-6) { pick = d; break; }
    }
    if (pick) selectDefect(pick.id);
  }
  var flyTimer = null, flyLast = 0;
  function fly(on) {
    S.fly = on;
    $('b-fly').classList.toggle('on', on);
    if (!on) return;
    flyLast = performance.now();
    function tick(now) {
      if (!S.fly) return;
      var dt = Math.min(0.1, (now - flyLast) / 1000); flyLast = now;
      step(dt * Math.max(0.1, Math.min(2, (CH1 - CH0) / 10)));
      if (S.cur >= CH1) { fly(false); return; }
      flyTimer = requestAnimationFrame(tick);
    }
    flyTimer = requestAnimationFrame(tick);
  }
  function setView(v) { S.view = v; S.az = 0; S.el = 0; render3d(); set('view', v); }
  document.addEventListener('keydown', function (e) {
    var k = e.key;
    if (k === 'ArrowRight') { if (e.shiftKey) step(0.1); else stepRing(1); }
    else if (k === 'ArrowLeft') { if (e.shiftKey) step(-0.1); else stepRing(-1); }
    else if (k === 'PageDown') step(1);
    else if (k === 'PageUp') step(-1);
    else if (k === 'Home') setCursor(CH0);
    else if (k === 'End') setCursor(CH1);
    else if (k === 'n') nextDefect(1);
    else if (k === 'p') nextDefect(-1);
    else if (k === 'f') fly(!S.fly);
    else if (k === 'i') setView('inside');
    else if (k === 'o') setView('outside');
    else if (k === '+' || k === '=') { S.span = Math.max(0.05, S.span / 2); drawHeat(); }
    else if (k === '-') { S.span = Math.min(1000, S.span * 2); drawHeat(); }
    else if (k === 't' && TH) { $('pane-compare').scrollIntoView(); }
    else return;
    e.preventDefault();
  });
  $('b-inside').addEventListener('click', function () { setView('inside'); });
  $('b-outside').addEventListener('click', function () { setView('outside'); });
  $('b-fly').addEventListener('click', function () { fly(!S.fly); });
  function clickToChainage(cv, e) {
    var rect = cv.getBoundingClientRect(), x = (e.clientX - rect.left) * cv.width / rect.width, win = windowOf();
    setCursor(win[0] + (x - 30) / (cv.width - 30) * win[1]);
  }
  $('heat').addEventListener('click', function (e) { clickToChainage($('heat'), e); });
  $('thick').addEventListener('click', function (e) { clickToChainage($('thick'), e); });
  $('heat-other').addEventListener('click', function (e) { clickToChainage($('heat-other'), e); });

  // ---- deep links: #chainage=12.34, #defect=3, #view=outside (joined by &)
  function applyHash() {
    var h = (location.hash || '').replace(/^#/, ''), kv = {};
    h.split('&').forEach(function (p) { var i = p.indexOf('='); if (i > 0) kv[decodeURIComponent(p.slice(0, i))] = decodeURIComponent(p.slice(i + 1)); });
    if (kv.view === 'inside' || kv.view === 'outside') S.view = kv.view;
    if (kv.span && isFinite(parseFloat(kv.span))) S.span = Math.max(0.05, parseFloat(kv.span));
    if (kv.defect !== undefined) {
      var row = document.querySelector('tr[data-defect-id="' + String(kv.defect).replace(/[^0-9A-Za-z_-]/g, '') + '"]');
      if (row) { row.click(); return; }  // the list's own click handler: the same path as a user's click
    }
    setCursor(kv.chainage !== undefined && isFinite(parseFloat(kv.chainage)) ? parseFloat(kv.chainage) : S.cur);
    // keys=ArrowRight,n,...: pressed in turn after the jump (the keyboard's own handler), to
    // link to "the ring after this one" and to test the keys.
    if (kv.keys) kv.keys.split(',').forEach(function (k) {
      document.dispatchEvent(new KeyboardEvent('keydown', { key: k, bubbles: true }));
    });
  }
  window.addEventListener('hashchange', applyHash);

  lists();
  mark('lists');
  build3d();
  mark('mesh');
  applyHash();
  mark('view');
  var rect = G ? G.renderer.domElement.getBoundingClientRect() : null;
  if (rect) set('canvas-rect', [Math.round(rect.left + window.scrollX), Math.round(rect.top + window.scrollY), Math.round(rect.width), Math.round(rect.height)].join(','));
  set('gl-variance', fx(glVariance(), 2));
  set('stills', STILLS.length);
  // The opening time: from the start of navigation until the 3-D pane's first frame was drawn
  // and read back (glVariance waits for it).
  mark('ready');
  set('ready-ms', state.getAttribute('data-t-ready-ms'));
  set('ready', 1);
})();

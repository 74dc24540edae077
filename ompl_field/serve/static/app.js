// The route service's web map: the field's terrain image (served by the server), clicks
// for start, goal and via points (or a tour's targets, or the sources of isochrones),
// routes of one or two vehicles with their figures and elevation profiles, isochrones at
// energy budgets. Everything comes from this server.
(function () {
  "use strict";
  var COLOURS = {A: "#e6194b", B: "#4363d8"};
  var $ = function (id) { return document.getElementById(id); };
  var map = L.map("map", {zoomSnap: 0.25, attributionControl: true});
  var state = {field: null, points: [], markers: [], layers: [], results: {}, busy: 0};
  window.omplMap = map;
  window.omplState = state;

  function status(text, error) {
    var s = $("status");
    s.textContent = text;
    s.className = error ? "error" : "";
  }

  function mode() { return document.querySelector("input[name=mode]:checked").value; }

  function fmt(v, unit, scale, digits) {
    return (v === null || v === undefined) ? "" : (v / scale).toFixed(digits) + " " + unit;
  }

  function getJSON(url) {
    return fetch(url).then(function (r) {
      return r.json().then(function (body) {
        if (!r.ok) {
          var e = body && body.error ? body.error : {message: r.statusText};
          throw new Error((e.parameter ? e.parameter + ": " : "") + e.message);
        }
        return body;
      });
    });
  }

  function lonlat(p) { return p.lng.toFixed(6) + "," + p.lat.toFixed(6); }

  function clearRoutes() {
    state.layers.forEach(function (l) { map.removeLayer(l); });
    state.layers = [];
    state.results = {};
    $("results").hidden = true;
    $("order").textContent = "";
    $("order").removeAttribute("data-reach-cells");
    ["A", "B"].forEach(function (k) {
      ["energy", "length", "gain", "loss", "seconds"].forEach(function (f) {
        var td = $(f + "-" + k);
        td.textContent = "";
        td.removeAttribute("data-energy-j");
      });
    });
    drawProfile();
  }

  function clearAll() {
    state.markers.forEach(function (m) { map.removeLayer(m); });
    state.markers = [];
    state.points = [];
    clearRoutes();
    status(mode() === "route" ? "Click the map to set the start." :
           mode() === "tour" ? "Click the targets, then Plan tour." : "Click the map to set a source.");
  }

  function label(i) {
    if (mode() === "tour") return "T" + (i + 1);
    if (mode() === "reach") return "source " + (i + 1);
    return i === 0 ? "start" : i === 1 ? "goal" : "via " + (i - 1);
  }

  function addMarker(p, text) {
    var m = L.circleMarker(p, {radius: 6, color: "#000", weight: 2, fillColor: "#fff", fillOpacity: 1})
      .bindTooltip(text, {permanent: true, direction: "right", className: "pt-label"}).addTo(map);
    state.markers.push(m);
  }

  function vehicles() {
    var out = [["A", $("vehicle-a").value]];
    if ($("vehicle-b").value) out.push(["B", $("vehicle-b").value]);
    return out;
  }

  function show(key, name, props) {
    $("results").hidden = false;
    $("name-" + key).textContent = key + ": " + name;
    var e = $("energy-" + key);
    e.textContent = fmt(props.energy_j, "MJ", 1e6, 3);
    e.setAttribute("data-energy-j", String(props.energy_j));
    $("length-" + key).textContent = fmt(props.length_m, "km", 1000, 3);
    $("gain-" + key).textContent = fmt(props.elevation_gain_m, "m", 1, 1);
    $("loss-" + key).textContent = fmt(props.elevation_loss_m, "m", 1, 1);
    $("seconds-" + key).textContent = fmt(props.seconds, "s", 1, 2);
  }

  function planRoute() {
    if (state.points.length < 2) return;
    clearRoutes();
    var pts = state.points;
    var q = "start=" + lonlat(pts[0]) + "&goal=" + lonlat(pts[1]);
    if (pts.length > 2) q += "&via=" + pts.slice(2).map(lonlat).join(";");
    var planner = $("planner").value.trim();
    if (planner) q += "&planner=" + encodeURIComponent(planner);
    var jobs = vehicles();
    status("planning " + jobs.map(function (j) { return j[1]; }).join(" and ") + " ...");
    Promise.all(jobs.map(function (j) {
      return getJSON("/route?" + q + "&vehicle=" + encodeURIComponent(j[1])).then(function (f) {
        var layer = L.geoJSON(f, {style: {color: COLOURS[j[0]], weight: 4, opacity: 0.9}}).addTo(map);
        state.layers.push(layer);
        state.results[j[0]] = f.properties;
        show(j[0], j[1], f.properties);
        return f;
      });
    })).then(function () {
      status("route planned (" + jobs.length + " vehicle" + (jobs.length > 1 ? "s" : "") + ")");
      drawProfile();
    }).catch(function (err) { status(err.message, true); drawProfile(); });
  }

  function planTour() {
    if (state.points.length < 2) { status("a tour needs at least two targets", true); return; }
    clearRoutes();
    var q = "points=" + state.points.map(lonlat).join(";") + "&closed=" + ($("closed").checked ? "true" : "false");
    var jobs = vehicles();
    status("planning the tour ...");
    Promise.all(jobs.map(function (j) {
      return getJSON("/tour?" + q + "&vehicle=" + encodeURIComponent(j[1])).then(function (fc) {
        var layer = L.geoJSON(fc, {style: {color: COLOURS[j[0]], weight: 4, opacity: 0.9}}).addTo(map);
        state.layers.push(layer);
        var p = fc.properties, gain = 0, loss = 0, prof = {distance_m: [], elevation_m: []}, off = 0;
        fc.features.forEach(function (f) {
          gain += f.properties.elevation_gain_m;
          loss += f.properties.elevation_loss_m;
          var c = f.geometry.coordinates, d = 0;
          for (var i = 0; i < c.length; i++) {
            if (i > 0) d += haversine(c[i - 1], c[i]);
            prof.distance_m.push(off + d);
            prof.elevation_m.push(c[i][2]);
          }
          off += d;
        });
        var props = {energy_j: p.energy_j, length_m: p.length_m, elevation_gain_m: gain, elevation_loss_m: loss,
                     seconds: p.seconds, profile: prof};
        state.results[j[0]] = props;
        show(j[0], j[1], props);
        $("order").textContent += j[0] + " order: " + p.order.map(function (n) {
          return "T" + (parseInt(n.slice(1), 10) + 1);
        }).join(" \u2192 ") + "  ";
      });
    })).then(function () { status("tour planned"); drawProfile(); })
      .catch(function (err) { status(err.message, true); drawProfile(); });
  }

  function planReach() {
    if (!state.points.length) return;
    clearRoutes();
    var mj = $("budgets").value.split(",").map(function (v) { return parseFloat(v); });
    if (!mj.length || mj.some(function (v) { return !(v > 0); })) {
      status("budgets: positive numbers of MJ, comma-separated (e.g. 20,50,100)", true);
      return;
    }
    var q = "source=" + state.points.map(lonlat).join(";") + "&budgets=" +
      mj.map(function (v) { return String(v * 1e6); }).join(",") + "&vehicle=" + encodeURIComponent($("vehicle-a").value);
    status("sweeping the field ...");
    getJSON("/reach?" + q).then(function (fc) {
      var n = fc.features.length;
      // the largest budget first, so that the smaller ones lie on top
      var layer = L.geoJSON({type: "FeatureCollection", features: fc.features.slice().reverse()}, {
        style: function (f) {
          var i = fc.features.indexOf(f);
          return {color: COLOURS.A, weight: 1, fillColor: COLOURS.A, fillOpacity: 0.08 + 0.3 * (n - i) / n};
        }
      }).addTo(map);
      state.layers.push(layer);
      var cells = fc.features.map(function (f) { return f.properties.cells; });
      var o = $("order");
      o.textContent = fc.features.map(function (f) {
        return (f.properties.level / 1e6).toFixed(3) + " MJ: " + f.properties.cells + " cells (" +
          (f.properties.area_m2 / 1e6).toFixed(2) + " km²)";
      }).join("; ");
      o.setAttribute("data-reach-cells", JSON.stringify(cells));
      status("isochrones of " + fc.properties.vehicle + " at " + n + " budget" + (n > 1 ? "s" : "") + " (" +
        fc.properties.seconds.toFixed(2) + " s)");
    }).catch(function (err) { status(err.message, true); });
  }

  function haversine(a, b) {
    var R = 6371008.8, r = Math.PI / 180;
    var dlat = (b[1] - a[1]) * r, dlon = (b[0] - a[0]) * r;
    var h = Math.pow(Math.sin(dlat / 2), 2) + Math.cos(a[1] * r) * Math.cos(b[1] * r) * Math.pow(Math.sin(dlon / 2), 2);
    return 2 * R * Math.asin(Math.sqrt(h));
  }

  function drawProfile() {
    var cv = $("profile"), g = cv.getContext("2d"), W = cv.width, H = cv.height, pad = 34;
    g.clearRect(0, 0, W, H);
    var keys = Object.keys(state.results).filter(function (k) { return state.results[k].profile; });
    if (!keys.length) return;
    var dmax = 0, zmin = Infinity, zmax = -Infinity;
    keys.forEach(function (k) {
      var p = state.results[k].profile;
      dmax = Math.max(dmax, p.distance_m[p.distance_m.length - 1] || 0);
      p.elevation_m.forEach(function (z) { if (z !== null) { zmin = Math.min(zmin, z); zmax = Math.max(zmax, z); } });
    });
    if (!(dmax > 0) || !isFinite(zmin)) return;
    if (zmax - zmin < 1) { zmax += 0.5; zmin -= 0.5; }
    var x = function (d) { return pad + (W - pad - 6) * d / dmax; };
    var y = function (z) { return H - 20 - (H - 30) * (z - zmin) / (zmax - zmin); };
    g.strokeStyle = "#999"; g.fillStyle = "#444"; g.font = "10px sans-serif"; g.lineWidth = 1;
    g.strokeRect(pad, 10, W - pad - 6, H - 30);
    g.fillText(zmax.toFixed(0) + " m", 0, 14);
    g.fillText(zmin.toFixed(0) + " m", 0, H - 20);
    g.fillText("0", pad, H - 6);
    g.fillText((dmax / 1000).toFixed(2) + " km", W - 50, H - 6);
    g.fillText("elevation profile", pad + 4, 22);
    keys.forEach(function (k) {
      var p = state.results[k].profile;
      g.strokeStyle = COLOURS[k]; g.lineWidth = 2; g.beginPath();
      for (var i = 0; i < p.distance_m.length; i++) {
        var px = x(p.distance_m[i]), py = y(p.elevation_m[i]);
        if (i === 0) g.moveTo(px, py); else g.lineTo(px, py);
      }
      g.stroke();
    });
  }

  map.on("click", function (ev) {
    var i = state.points.length;
    if (mode() === "route" && i >= 10) { status("at most 8 via points", true); return; }
    if (mode() === "tour" && i >= 12) { status("at most 12 targets", true); return; }
    if (mode() === "reach" && i >= 4) { status("at most 4 sources", true); return; }
    state.points.push(ev.latlng);
    addMarker(ev.latlng, label(i));
    if (mode() === "reach") {
      planReach();
    } else if (mode() === "route") {
      if (state.points.length === 1) status("Now click the goal.");
      else planRoute();
    } else {
      status(state.points.length + " target" + (state.points.length > 1 ? "s" : "") + "; Plan tour when ready");
    }
  });

  document.querySelectorAll("input[name=mode]").forEach(function (r) {
    r.addEventListener("change", function () {
      $("tour-controls").hidden = mode() !== "tour";
      $("reach-controls").hidden = mode() !== "reach";
      clearAll();
    });
  });
  $("clear").addEventListener("click", clearAll);
  $("plan-tour").addEventListener("click", planTour);
  ["vehicle-a", "vehicle-b", "planner"].forEach(function (id) {
    $(id).addEventListener("change", function () {
      if (mode() === "route") planRoute();
      else if (mode() === "reach") planReach();
    });
  });
  $("budgets").addEventListener("change", function () { if (mode() === "reach") planReach(); });

  getJSON("/field").then(function (f) {
    state.field = f;
    $("field-name").textContent = f.name + ", " + f.rows + " \u00d7 " + f.cols + " cells of " + f.cell_size_m +
      " m (" + f.crs + ")";
    f.vehicles.forEach(function (v) {
      var a = document.createElement("option"), b = document.createElement("option");
      a.value = b.value = a.textContent = b.textContent = v;
      if (v === f.default_vehicle) a.selected = true;
      $("vehicle-a").appendChild(a);
      $("vehicle-b").appendChild(b);
    });
    L.imageOverlay("/terrain.png", f.image_bounds, {attribution: "terrain: " + f.name}).addTo(map);
    map.fitBounds(f.image_bounds);
    var lg = $("legend");
    f.classes.forEach(function (c) {
      var d = document.createElement("div"), s = document.createElement("span");
      s.className = "swatch"; s.style.background = c.colour;
      d.appendChild(s);
      d.appendChild(document.createTextNode(c.name + (c.passable ? "" : " (impassable)")));
      lg.appendChild(d);
    });
    document.body.setAttribute("data-ready", "1");
  }).catch(function (err) { status("cannot load the field: " + err.message, true); });
}());

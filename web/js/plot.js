// uPlot (vendored, web/vendor) with bounded data: every chart keeps at most `max` points.

import uPlot from "/static/vendor/uPlot.esm.js";

export function chart(el, { title, series, width = 640, height = 240, xLabel = "t (s)", yLabel = "", xLog = false }) {
  const opts = {
    title, width, height,
    scales: { x: xLog ? { time: false, distr: 3 } : { time: false } },
    axes: [{ label: xLabel }, { label: yLabel }],
    series: [{ label: xLabel }, ...series.map((s) => ({ label: s.label, stroke: s.stroke, width: 1.5, dash: s.dash }))],
  };
  const data = [[], ...series.map(() => [])];
  return new uPlot(opts, data, el);
}

// A rolling time window fed by live frames: arrays are trimmed to `max` points.
export class Rolling {
  constructor(plot, max = 2000) {
    this.plot = plot;
    this.max = max;
    this.data = plot.data.map(() => []);
  }

  push(columns) {
    columns.forEach((col, i) => {
      const a = this.data[i];
      for (const v of col) a.push(v);
      if (a.length > this.max) a.splice(0, a.length - this.max);
    });
    this.plot.setData(this.data);
  }

  clear() {
    this.data = this.plot.data.map(() => []);
    this.plot.setData(this.data);
  }
}

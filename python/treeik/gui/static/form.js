// The parameter form, built from GET /api/defaults: the rows of the core's parameter
// table (type, bounds, choices, a default per preset, help), so the page offers exactly
// what the engine accepts.

export class ParamForm {
  constructor(root, specs, onChange) {
    this.root = root;
    this.specs = specs;
    this.inputs = new Map();
    this.onChange = onChange;
    for (const spec of specs) this.root.appendChild(this.field(spec));
  }

  field(spec) {
    const label = document.createElement("label");
    label.className = "field";
    label.title = spec.help + (spec.exclusive_minimum ? ` (more than ${spec.minimum})` : "");
    const caption = document.createElement("span");
    caption.textContent = spec.label + (spec.percent ? " (%)" : "");
    label.appendChild(caption);
    let input;
    if (spec.type === "choice") {
      input = document.createElement("select");
      for (const c of spec.choices) {
        const o = document.createElement("option");
        o.value = o.textContent = c;
        input.appendChild(o);
      }
    } else if (spec.type === "bool") {
      input = document.createElement("select");
      for (const [v, t] of [["true", "on"], ["false", "off"]]) {
        const o = document.createElement("option");
        o.value = v;
        o.textContent = t;
        input.appendChild(o);
      }
    } else {
      input = document.createElement("input");
      if (spec.type === "paths") {
        input.type = "text";
        input.placeholder = "L, R (the first branching level)";
        label.classList.add("wide");
      } else {
        input.type = "number";
        const k = spec.percent ? 100 : 1;
        if (spec.minimum !== null) input.min = spec.minimum * k;
        if (spec.maximum !== null) input.max = spec.maximum * k;
        input.step = spec.type === "int" ? "1" : "any";
      }
    }
    input.id = `param-${spec.name}`;
    input.name = spec.name;
    input.addEventListener("input", () => {
      label.classList.toggle("invalid", !this.valid(spec));
      this.onChange(spec.name);
    });
    label.appendChild(input);
    this.inputs.set(spec.name, { spec, input, label });
    return label;
  }

  valid(spec) {
    const { input } = this.inputs.get(spec.name);
    if (spec.type === "paths" || (spec.optional && input.value.trim() === "")) return true;
    if (!input.checkValidity || !input.checkValidity() || input.value === "") return false;
    const k = spec.percent ? 100 : 1;
    return !(spec.exclusive_minimum && Number(input.value) <= spec.minimum * k);
  }

  /** Put values (protocol units: fractions, not percent) into the fields. */
  set(values) {
    for (const [name, v] of Object.entries(values)) {
      const entry = this.inputs.get(name);
      if (!entry) continue;
      const { spec, input, label } = entry;
      if (spec.type === "bool") input.value = v ? "true" : "false";
      else if (spec.type === "paths") input.value = Array.isArray(v) ? v.join(", ") : "";
      else if (v === null) input.value = "";
      else if (spec.percent) input.value = String(Math.round(v * 1e6) / 1e4);
      else input.value = String(v);
      label.classList.remove("invalid");
    }
  }

  /** The parameters as the protocol's params object; throws an Error naming a bad field. */
  get() {
    const out = {};
    for (const { spec, input, label } of this.inputs.values()) {
      const raw = input.value.trim();
      let v;
      if (spec.type === "choice") v = raw;
      else if (spec.type === "bool") v = raw === "true";
      else if (spec.type === "paths") {
        v = raw === "" ? null : raw.split(/[\s,]+/).filter(Boolean).map((p) => p.toUpperCase());
      } else if (spec.optional && raw === "") {
        v = null;
      } else {
        v = Number(raw);
        if (raw === "" || !Number.isFinite(v)) {
          label.classList.add("invalid");
          throw new Error(`${spec.label}: enter a number`);
        }
        if (spec.percent) v = v / 100;
        if (spec.type === "int" && !Number.isInteger(v)) {
          label.classList.add("invalid");
          throw new Error(`${spec.label}: enter a whole number`);
        }
        if (!this.valid(spec)) {
          label.classList.add("invalid");
          throw new Error(`${spec.label}: ${spec.help}; accepted: ${rangeText(spec)}`);
        }
      }
      out[spec.name] = v;
    }
    return out;
  }
}

/** A row's accepted range as text, e.g. "2 to 20000" or "more than 0, at most 360". */
function rangeText(spec) {
  const k = spec.percent ? 100 : 1;
  const unit = spec.percent ? " %" : "";
  const lo = spec.minimum === null ? null : spec.minimum * k;
  const hi = spec.maximum === null ? null : spec.maximum * k;
  if (spec.exclusive_minimum) return `more than ${lo}${hi === null ? "" : `, at most ${hi}`}${unit}`;
  if (lo !== null && hi !== null) return `${lo} to ${hi}${unit}`;
  return lo !== null ? `at least ${lo}${unit}` : `at most ${hi}${unit}`;
}

// The parameter form, built from GET /api/defaults: every engine parameter with
// the original program's defaults, bounds and operator names.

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
    label.title = spec.help;
    const caption = document.createElement("span");
    caption.textContent = spec.label + (spec.percent ? " (%)" : "");
    label.appendChild(caption);
    let input;
    if (spec.kind === "choice") {
      input = document.createElement("select");
      for (const c of spec.choices) {
        const o = document.createElement("option");
        o.value = o.textContent = c;
        input.appendChild(o);
      }
    } else if (spec.kind === "bool") {
      input = document.createElement("select");
      for (const [v, t] of [["true", "on"], ["false", "off"]]) {
        const o = document.createElement("option");
        o.value = v;
        o.textContent = t;
        input.appendChild(o);
      }
    } else {
      input = document.createElement("input");
      if (spec.kind === "paths") {
        input.type = "text";
        input.placeholder = "L, R (the first branching level)";
        label.classList.add("wide");
      } else {
        input.type = "number";
        const k = spec.percent ? 100 : 1;
        if (spec.min !== undefined) input.min = spec.min * k;
        if (spec.max !== undefined) input.max = spec.max * k;
        input.step = spec.kind === "int" ? "1" : "any";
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
    return input.checkValidity ? input.checkValidity() && input.value !== "" || spec.kind === "paths" : true;
  }

  /** Put values (protocol units: fractions, not percent) into the fields. */
  set(values) {
    for (const [name, v] of Object.entries(values)) {
      const entry = this.inputs.get(name);
      if (!entry) continue;
      const { spec, input, label } = entry;
      if (spec.kind === "bool") input.value = v ? "true" : "false";
      else if (spec.kind === "paths") input.value = Array.isArray(v) ? v.join(", ") : "";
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
      if (spec.kind === "choice") v = raw;
      else if (spec.kind === "bool") v = raw === "true";
      else if (spec.kind === "paths") {
        v = raw === "" ? null : raw.split(/[\s,]+/).filter(Boolean).map((p) => p.toUpperCase());
      } else {
        v = Number(raw);
        if (raw === "" || !Number.isFinite(v)) {
          label.classList.add("invalid");
          throw new Error(`${spec.label}: enter a number`);
        }
        if (spec.percent) v = v / 100;
        if (spec.kind === "int" && !Number.isInteger(v)) {
          label.classList.add("invalid");
          throw new Error(`${spec.label}: enter a whole number`);
        }
      }
      out[spec.name] = v;
    }
    return out;
  }
}

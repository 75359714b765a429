// Tables of tools/report pages: sortable (click a column's name; again to reverse), filterable
// (a box under each name: text to find, or a comparison such as >0.5, <=1e-3, =done, !=done;
// = alone finds empty cells) and paged. The rows are the JSON in the table's
// <script type="application/json"> element; nothing is fetched.
"use strict";

function cycloFormat(v) {
  if (v === null) return "";
  if (typeof v !== "number") return String(v);
  if (Number.isInteger(v) && Math.abs(v) < 1e15) return String(v);
  const a = Math.abs(v);
  if (a !== 0 && (a < 1e-3 || a >= 1e6)) return v.toExponential(4).replace(/\.?0+e/, "e");
  return String(Number(v.toPrecision(6)));
}

// null last in either direction; numbers before text.
function cycloCompare(a, b) {
  if (a === b) return 0;
  if (a === null) return 1;
  if (b === null) return -1;
  const na = typeof a === "number", nb = typeof b === "number";
  if (na && nb) return a - b;
  if (na !== nb) return na ? -1 : 1;
  return String(a).localeCompare(String(b), undefined, {numeric: true});
}

// A predicate for one column's filter text.
function cycloFilter(text) {
  text = text.trim();
  if (!text) return null;
  const m = /^(<=|>=|!=|<|>|=)\s*(.*)$/.exec(text);
  if (!m) {
    const needle = text.toLowerCase();
    return v => cycloFormat(v).toLowerCase().includes(needle);
  }
  const op = m[1], operand = m[2];
  const x = operand === "" ? NaN : Number(operand);
  if (operand === "" && (op === "=" || op === "!=")) return v => (v === null) === (op === "=");
  const numeric = !Number.isNaN(x);
  return v => {
    if (v === null) return op === "!=";
    const c = numeric && typeof v === "number" ? v - x
        : String(v).localeCompare(operand, undefined, {numeric: true});
    return {"<": c < 0, "<=": c <= 0, ">": c > 0, ">=": c >= 0, "=": c === 0, "!=": c !== 0}[op];
  };
}

function cycloTable(holder) {
  const spec = JSON.parse(holder.querySelector("script[type='application/json']").textContent);
  const columns = spec.columns, all = spec.rows, titles = spec.titles || [];
  const numeric = columns.map((_, c) => all.some(r => typeof r[c] === "number") &&
      all.every(r => r[c] === null || typeof r[c] === "number"));
  const filters = columns.map(() => null);
  let rows = all, sortColumn = -1, descending = false, page = 0, pageSize = spec.page || 100;

  const el = (tag, props, ...children) => {
    const e = Object.assign(document.createElement(tag), props || {});
    children.forEach(ch => e.append(ch));
    return e;
  };
  const count = el("span", {className: "count"});
  const first = el("button", {type: "button", textContent: "\u00ab", title: "first page"});
  const prev = el("button", {type: "button", textContent: "\u2039", title: "previous page",
                             className: "prev"});
  const where = el("span", {className: "page"});
  const next = el("button", {type: "button", textContent: "\u203a", title: "next page",
                             className: "next"});
  const last = el("button", {type: "button", textContent: "\u00bb", title: "last page"});
  const size = el("select", {title: "rows per page", className: "page-size"});
  for (const n of [10, 25, 100, 500, 2000])
    size.append(el("option", {value: n, textContent: n + " a page", selected: n === pageSize}));
  const bar = el("div", {className: "table-bar"}, count, first, prev, where, next, last, size);

  const head = el("tr"), filterRow = el("tr", {className: "filters"});
  const body = el("tbody");
  columns.forEach((name, c) => {
    const button = el("button", {type: "button", textContent: name, title: titles[c] || name});
    button.addEventListener("click", () => {
      descending = sortColumn === c ? !descending : false;
      sortColumn = c;
      head.querySelectorAll("th").forEach((th, i) => th.setAttribute("aria-sort",
          i !== c ? "none" : descending ? "descending" : "ascending"));
      apply();
    });
    head.append(el("th", {className: numeric[c] ? "num" : ""}, button));
    const input = el("input", {type: "search", placeholder: "filter",
                               title: "filter " + name + ": text, or <, <=, >, >=, =, != a value",
                               size: 6});
    input.addEventListener("input", () => {
      filters[c] = cycloFilter(input.value);
      apply();
    });
    filterRow.append(el("th", {}, input));
  });
  const table = el("table", {className: "data"}, el("thead", {}, head, filterRow), body);
  holder.append(bar, el("div", {className: "scroll"}, table));

  function apply() {
    rows = all.filter(r => filters.every((f, c) => !f || f(r[c])));
    if (sortColumn >= 0) {
      const s = sortColumn;
      rows = rows.map((r, i) => [r, i]).sort((a, b) => {
        const c = cycloCompare(a[0][s], b[0][s]);
        if (c === 0) return a[1] - b[1];  // stable
        if (a[0][s] === null || b[0][s] === null) return c;  // empty cells stay last
        return descending ? -c : c;
      }).map(p => p[0]);
    }
    page = 0;
    render();
  }

  function render() {
    const pages = Math.max(1, Math.ceil(rows.length / pageSize));
    page = Math.min(page, pages - 1);
    body.replaceChildren(...rows.slice(page * pageSize, (page + 1) * pageSize).map(r =>
      el("tr", {}, ...r.map((v, c) => el("td", {className: numeric[c] ? "num" : "",
                                                  textContent: cycloFormat(v)})))));
    const plural = n => n + (n === 1 ? " row" : " rows");
    count.textContent = rows.length === all.length ? plural(all.length)
        : rows.length + " of " + plural(all.length);
    where.textContent = "page " + (page + 1) + " of " + pages;
    first.disabled = prev.disabled = page === 0;
    next.disabled = last.disabled = page >= pages - 1;
  }

  first.addEventListener("click", () => { page = 0; render(); });
  prev.addEventListener("click", () => { page -= 1; render(); });
  next.addEventListener("click", () => { page += 1; render(); });
  last.addEventListener("click", () => { page = Infinity; render(); });
  size.addEventListener("change", () => { pageSize = Number(size.value); page = 0; render(); });
  render();
}

document.querySelectorAll("div.table[data-table]").forEach(cycloTable);

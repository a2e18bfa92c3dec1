// Colours and lines shared by the plots and the 3D view.
export const LAW_COLOURS = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#8c564b', '#e377c2', '#17becf'];
const BASE_LAWS = ['link-sine', 'line-cubic', 'line-soft', 'fastest'];

// a move's line: the colour of its law, dotted for the paper's case as written (infeasible)
export function lawLine(name, k, width = 2) {
  const asWritten = name.startsWith('as-written');
  const base = BASE_LAWS.indexOf(asWritten ? name.replace(/^as-written_/, '') : name);
  return { color: LAW_COLOURS[(base >= 0 ? base : k) % 8], width, dash: asWritten ? 'dot' : 'solid' };
}

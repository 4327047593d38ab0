// The transport: play, start, end, frame steps, loop, speed, markers.

import { $ } from '../dom.js';

export class Transport {
  constructor(app) {
    $('btn-play').onclick = () => app.togglePlay();
    $('btn-start').onclick = () => { app.pause(); app.setTime(0, { scrub: true }); };
    $('btn-end').onclick = () => { app.pause(); app.setTime(app.duration(), { scrub: true }); };
    $('btn-prev').onclick = () => app.step(-1);
    $('btn-next').onclick = () => app.step(1);
    $('chk-loop').onchange = (e) => app.store.act.setLoop(e.target.checked);
    $('play-speed').onchange = (e) => app.store.act.setSpeed(+e.target.value);
    $('btn-marker').onclick = () => app.addMarker(app.time);
    // buttons do not keep the keyboard focus: Space must play, not click the last button
    for (const b of document.querySelectorAll('button')) b.addEventListener('mouseup', () => b.blur());
  }
}

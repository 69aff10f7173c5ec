(function(){
  'use strict';
  var cards = Array.prototype.slice.call(document.querySelectorAll('article.card'));
  var main = document.querySelector('main'), form = document.getElementById('filters');
  var count = document.getElementById('count'), order = 'report';
  // the sort keys, read once (a dataset read per comparison is slow on 10,000 cards)
  var keyed = cards.map(function(c, i){
    return {card: c, report: i, name: c.dataset.name, wall: -Number(c.dataset.wall), rss: -Number(c.dataset.rss)};
  });
  function sortCards(key){
    var sorted = keyed.slice().sort(function(a, b){
      return a[key] < b[key] ? -1 : a[key] > b[key] ? 1 : a.report - b.report; });
    var frag = document.createDocumentFragment();
    sorted.forEach(function(k){ frag.appendChild(k.card); });
    main.appendChild(frag);
    order = key;
  }
  function apply(){
    var show = form.show.value, step = form.step.value, q = form.q.value.toLowerCase().trim(), n = 0;
    var stepKey = ' ' + step + ' ';
    for (var i = 0; i < cards.length; i++) {
      var d = cards[i].dataset;
      var ok = (show === 'all' || (show === 'failed' && d.failed === '1') || (show === 'warnings' && d.warned === '1'))
        && (step === '' || d.steps.indexOf(stepKey) >= 0) && (q === '' || d.search.indexOf(q) >= 0);
      if (cards[i].hidden === ok) cards[i].hidden = !ok;
      if (ok) n++;
    }
    if (form.sort.value !== order) sortCards(form.sort.value);
    count.textContent = n + ' of ' + cards.length + ' shown';
  }
  form.addEventListener('input', apply);
  form.addEventListener('change', apply);
  form.hidden = false;
  apply();

  // the 3D view: one at a time, its module loaded on the first click
  var dialog = document.getElementById('viewer'), status = document.getElementById('viewer-status');
  var offline = location.protocol === 'file:', viewer = null, viewerModule = null;
  function loadScript(src){
    return new Promise(function(resolve, reject){
      var s = document.createElement('script');
      s.src = src;
      s.onload = function(){ s.remove(); resolve(); };
      s.onerror = function(){ s.remove(); reject(new Error('could not load ' + src)); };
      document.head.appendChild(s);
    });
  }
  // A page opened as a file may not import module files (Chromium) or fetch files (Chromium,
  // Firefox), but it runs classic scripts: modules.js holds each module's text, and each becomes
  // a Blob URL with its import specifiers rewritten to the Blob URLs of the modules they name
  // (resolved by the same map as the import map; the viewer's modules have no cycles).
  function blobModules(mods){
    var urls = {}, has = function(o, k){ return Object.prototype.hasOwnProperty.call(o, k); };
    function resolve(spec, from){
      if (has(mods.imports, spec) && spec.slice(-1) !== '/') return mods.imports[spec];
      for (var key in mods.imports) {
        if (key.slice(-1) === '/' && spec.indexOf(key) === 0) return mods.imports[key] + spec.slice(key.length);
      }
      return /^\.\.?\//.test(spec) ? new URL(spec, 'http://viewer/' + from).pathname.slice(1) : null;
    }
    function url(path){
      if (!has(urls, path)) {
        var text = mods.sources[path].replace(/(\bfrom\s*|\bimport\s*\(?\s*)(['"])([^'"\n]+)\2/g,
          function(all, keyword, quote, spec){
            var target = resolve(spec, path);
            return target !== null && has(mods.sources, target) ? keyword + quote + url(target) + quote : all;
          });
        urls[path] = URL.createObjectURL(new Blob([text], {type: 'text/javascript'}));
      }
      return urls[path];
    }
    return url(mods.entry);
  }
  function importViewer(){
    if (!viewerModule) {
      viewerModule = offline
        ? loadScript(dialog.dataset.modules).then(function(){ return import(blobModules(window.bumpkitModules)); })
        : import(dialog.dataset.entry);
      viewerModule.catch(function(){ viewerModule = null; });
    }
    return viewerModule;
  }
  // what the viewer loads: the GLB's URL, or for a file: page its bytes from the script that carries them
  function glbSource(button){
    if (!offline) return Promise.resolve(button.dataset.glb);
    var script = button.dataset.glbScript;
    if (!script) {
      return Promise.reject(new Error('the GLB is over ' + dialog.dataset.inlineMib + ' MiB, more than a page '
        + 'opened as a file carries: serve the folder over HTTP (e.g. "python3 -m http.server" in the folder '
        + 'above the page and the outputs) and open the page from there'));
    }
    return loadScript(script).then(function(){
      var store = window.bumpkitGlb || {}, b64 = store[script];
      delete store[script];
      if (typeof b64 !== 'string') throw new Error(script + ' holds no GLB');
      var bin = atob(b64), bytes = new Uint8Array(bin.length);
      for (var i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
      return bytes.buffer;
    });
  }
  function openView(button){
    document.getElementById('viewer-name').textContent = button.dataset.name;
    status.textContent = 'loading ' + button.dataset.glb + ' ...';
    dialog.dataset.state = 'loading';
    if (!dialog.open) dialog.showModal();
    Promise.all([importViewer(), glbSource(button)]).then(function(loaded){
      if (viewer) viewer.dispose();
      viewer = loaded[0].createViewer(document.getElementById('viewer-canvas'), dialog.querySelector('form'));
      return viewer.load(loaded[1]);
    }).then(function(info){
      status.textContent = info;
      dialog.dataset.state = 'ready';
    }, function(err){
      status.textContent = 'Could not show ' + button.dataset.glb + ': ' + (err && err.message || err);
      dialog.dataset.state = 'error';
    });
  }
  dialog.addEventListener('close', function(){ if (viewer) { viewer.dispose(); viewer = null; } });
  Array.prototype.forEach.call(document.querySelectorAll('button.view3d'), function(b){
    b.hidden = false;
    b.addEventListener('click', function(){ openView(b); });
  });
})();
